#!/usr/bin/env bash
# Container entry: a virtual display (Xvfb :99), a VNC server on it, noVNC in front of that on
# port 6080, then the given command (default: the station with rviz) in the sourced workspace.
#
# Environment:
#   VIEWER=0             no display, VNC or noVNC (a headless run: scripts/demo, make test)
#   NOVNC_LISTEN=a:p     where noVNC listens (default 0.0.0.0:6080, see below)
#
# Security (docs/container.md):
# - x11vnc listens on the container's loopback only (-localhost, no IPv6). It has no password
#   (-nopw) *only because of that*: nothing outside this network namespace can reach it; the
#   one client is websockify below, in the same namespace.
# - noVNC (websockify) has to listen on the container's own interface (0.0.0.0 inside the
#   container's network namespace): docker's and podman's published ports (-p / compose
#   `ports:`) forward to the container's address, not to its loopback, so 127.0.0.1 here would
#   make the viewer unreachable. What limits who can reach it is the publishing side:
#   docker/compose.yaml publishes it on the host's 127.0.0.1 only. With host networking
#   (--network host, or a plain chroot) 0.0.0.0 would be every host interface: set
#   NOVNC_LISTEN=127.0.0.1:6080 there.
# - ROS: every node runs in this one container, so they advertise and reach each other on
#   127.0.0.1 (ROS_IP / ROS_HOSTNAME below); the master's port is not published.
set -euo pipefail

export ROS_IP=127.0.0.1
export ROS_HOSTNAME=127.0.0.1
export DISPLAY="${DISPLAY:-:99}"

if [ "${VIEWER:-1}" != 0 ]; then
  n="${DISPLAY#:}"; n="${n%%.*}"
  rm -f "/tmp/.X${n}-lock" "/tmp/.X11-unix/X${n}"     # stale ones of a restarted container
  Xvfb "$DISPLAY" -screen 0 1920x1080x24 +extension GLX +render -noreset -nolisten tcp \
    > /tmp/xvfb.log 2>&1 &
  for _ in $(seq 100); do [ -S "/tmp/.X11-unix/X${n}" ] && break; sleep 0.1; done
  [ -S "/tmp/.X11-unix/X${n}" ] || { cat /tmp/xvfb.log >&2; echo "entrypoint: Xvfb did not start" >&2; exit 1; }
  # loopback only, so no password (see above)
  x11vnc -display "$DISPLAY" -localhost -noipv6 -rfbport 5900 -nopw -forever -shared -quiet \
    > /tmp/x11vnc.log 2>&1 &
  websockify --web /usr/share/novnc "${NOVNC_LISTEN:-0.0.0.0:6080}" 127.0.0.1:5900 \
    > /tmp/websockify.log 2>&1 &
fi

# catkin's setup.bash reads variables it may not have set
set +u
# shellcheck disable=SC1091
source /station/scripts/env.sh
set -u
exec "$@"
