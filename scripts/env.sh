# Source this file (bash) to use the station from a shell:  source scripts/env.sh
# Puts the venv first on PATH and sources the catkin workspace.
_st_root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
if [ ! -f "$_st_root/catkin_ws/devel/setup.bash" ]; then
  echo "env.sh: workspace not built; run 'make setup' first" >&2
else
  export PATH="$_st_root/.venv/bin:$PATH"
  export VIRTUAL_ENV="$_st_root/.venv"
  # shellcheck disable=SC1091
  source "$_st_root/catkin_ws/devel/setup.bash"
  export ROS_PYTHON_VERSION=3
  export PYTHONNOUSERSITE=1
fi
unset _st_root
