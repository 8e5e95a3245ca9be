/* loopback_bind.so: an LD_PRELOAD shim that turns a bind() to every IPv4 interface (0.0.0.0) into
 * a bind() to the loopback (127.0.0.1), for the processes of a station that must not be reachable
 * from the network (issue 25).
 *
 * Why: with ROS_IP=127.0.0.1 rospy and roscpp's TCPROS servers bind the loopback, but roscpp's
 * XML-RPC server (xmlrpcpp's XmlRpcSocket::bind) binds INADDR_ANY whatever ROS_IP says, so a C++
 * node (rosout, robot_state_publisher) answers anyone on the LAN: its `shutdown` call kills it.
 * scripts/env.sh preloads this shim while ROS_IP is a loopback address (the default); with a
 * multi-machine ROS_IP it does not. Built by scripts/setup into .venv/lib/.
 *
 * STATION_BIND_ADDR (an IPv4 address), if set, is bound instead of the loopback: a station spread
 * over two machines (docs/real_cell.md) then listens on its link to the other machine only, not on
 * every interface (the detector-in-a-second-network-namespace test runs that way).
 *
 * Only AF_INET binds to INADDR_ANY are changed; every other bind() goes through untouched.
 */
#define _GNU_SOURCE
#include <arpa/inet.h>
#include <dlfcn.h>
#include <netinet/in.h>
#include <stdlib.h>
#include <string.h>
#include <sys/socket.h>

int bind(int fd, const struct sockaddr *addr, socklen_t len)
{
    static int (*real_bind)(int, const struct sockaddr *, socklen_t) = 0;
    static struct in_addr target;
    if (!real_bind) {
        const char *want = getenv("STATION_BIND_ADDR");
        if (!want || !*want || inet_pton(AF_INET, want, &target) != 1)
            target.s_addr = htonl(INADDR_LOOPBACK);
        real_bind = (int (*)(int, const struct sockaddr *, socklen_t))dlsym(RTLD_NEXT, "bind");
    }
    if (addr && addr->sa_family == AF_INET && len >= (socklen_t)sizeof(struct sockaddr_in)) {
        struct sockaddr_in in;
        memcpy(&in, addr, sizeof in);
        if (in.sin_addr.s_addr == htonl(INADDR_ANY)) {
            in.sin_addr = target;
            return real_bind(fd, (const struct sockaddr *)&in, sizeof in);
        }
    }
    return real_bind(fd, addr, len);
}
