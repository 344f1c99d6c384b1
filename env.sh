# shellcheck shell=bash
# Source me (bash):  source env.sh
# Activates .venv (ROS 2 Jazzy from PyPI) and the colcon install space (install/), so that
# `import rclpy, arm_interfaces.srv, arm_model` work and
# `ament_index_python.get_package_prefix('arm_model')` finds install/arm_model.
# Run `bash setup.sh` once before. Leaves the shell's options (set -e/-u ...) as they were.

_arm_env_root="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
if [ ! -f "$_arm_env_root/.venv/bin/activate" ] || [ ! -f "$_arm_env_root/install/setup.bash" ]; then
  echo "env.sh: no .venv or install/ in $_arm_env_root: run 'bash setup.sh' first" >&2
  unset _arm_env_root
  # shellcheck disable=SC2317
  return 1 2>/dev/null || exit 1
fi
_arm_env_opts="$(set +o)"  # (command substitution drops errexit: note it apart)
case $- in *e*) _arm_env_opts="$_arm_env_opts"$'\n''set -e' ;; esac
set +eu

# shellcheck disable=SC1091
source "$_arm_env_root/.venv/bin/activate"

# The venv is the underlay: the ROS wheels install their packages (and ament index) there.
case ":${AMENT_PREFIX_PATH:-}:" in
  *":$VIRTUAL_ENV:"*) ;;
  *) export AMENT_PREFIX_PATH="$VIRTUAL_ENV${AMENT_PREFIX_PATH:+:$AMENT_PREFIX_PATH}" ;;
esac
case ":${CMAKE_PREFIX_PATH:-}:" in
  *":$VIRTUAL_ENV:"*) ;;
  *) export CMAKE_PREFIX_PATH="$VIRTUAL_ENV${CMAKE_PREFIX_PATH:+:$CMAKE_PREFIX_PATH}" ;;
esac

# The overlay: arm_interfaces, arm_model (AMENT_PREFIX_PATH, PYTHONPATH, LD_LIBRARY_PATH, PATH).
# shellcheck disable=SC1091
source "$_arm_env_root/install/setup.bash"
# colcon leaves a trailing ':' (an empty entry, i.e. the current directory) when the
# variable was unset before: drop empty entries.
_arm_env_clean() { local IFS=:; local out="" p; for p in $1; do [ -n "$p" ] && out="${out:+$out:}$p"; done; printf '%s' "$out"; }
for _arm_env_var in LD_LIBRARY_PATH PYTHONPATH AMENT_PREFIX_PATH CMAKE_PREFIX_PATH PATH; do
  if [ -n "${!_arm_env_var+x}" ]; then
    export "$_arm_env_var=$(_arm_env_clean "${!_arm_env_var}")"
  fi
done
unset -f _arm_env_clean
unset _arm_env_var

eval "$_arm_env_opts"
unset _arm_env_root _arm_env_opts
