#!/usr/bin/env bash
# Container entry: a virtual display, VNC on it, noVNC on :6080, then the given command
# (default: the station with rviz) in the sourced workspace.
set -euo pipefail
export DISPLAY=:99
Xvfb :99 -screen 0 1920x1080x24 +extension GLX +render -noreset &
sleep 1
x11vnc -display :99 -forever -nopw -shared -quiet -rfbport 5900 &
websockify --web /usr/share/novnc 0.0.0.0:6080 127.0.0.1:5900 &
source /station/scripts/env.sh
exec "$@"
