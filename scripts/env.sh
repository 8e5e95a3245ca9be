# Source this file (bash) to use the station from a shell:
#   source scripts/env.sh                  the venv and the workspace's devel space
#   source scripts/env.sh --install DIR    the venv and an install space (scripts/setup --install DIR)
#                                          only: not the source or devel trees
# Puts the venv first on PATH and sources the catkin workspace. The station binds to the loopback
# unless ROS_IP / ROS_HOSTNAME are set before (docs/real_cell.md: several machines; there
# STATION_BIND_ADDR makes every node listen on that address only).
_st_root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
_st_setup="$_st_root/catkin_ws/devel/setup.bash"
if [ "${1:-}" = "--install" ]; then
  _st_setup="$(realpath -m "${2:?env.sh: --install needs the install folder}")/setup.bash"
fi
if [ ! -f "$_st_setup" ]; then
  echo "env.sh: $_st_setup not found; run 'make setup' (or scripts/setup --install DIR) first" >&2
else
  export PATH="$_st_root/.venv/bin:$PATH"
  export VIRTUAL_ENV="$_st_root/.venv"
  # shellcheck disable=SC1090
  source "$_st_setup"
  export ROS_PYTHON_VERSION=3
  export PYTHONNOUSERSITE=1
  : "${ROS_IP:=127.0.0.1}" "${ROS_HOSTNAME:=127.0.0.1}"
  export ROS_IP ROS_HOSTNAME
  # on the loopback only, C++ nodes too: roscpp's XML-RPC server binds 0.0.0.0 whatever ROS_IP
  # says; the shim (scripts/loopback_bind.c) makes such binds 127.0.0.1
  # STATION_BIND_ADDR (several machines: this computer's address on the link to the others) binds
  # that address instead of the loopback, and not every interface
  case "${STATION_BIND_ADDR:+bind}$ROS_IP" in
    bind*|127.*|localhost)
      if [ -f "$_st_root/.venv/lib/loopback_bind.so" ]; then
        case ":${LD_PRELOAD:-}:" in
          *":$_st_root/.venv/lib/loopback_bind.so:"*) ;;
          *) export LD_PRELOAD="$_st_root/.venv/lib/loopback_bind.so${LD_PRELOAD:+:$LD_PRELOAD}" ;;
        esac
      fi ;;
  esac
fi
unset _st_root _st_setup
