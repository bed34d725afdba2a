# Source this file (bash or zsh) to use kneesim's environment in a shell:
#   source scripts/env.sh
# It activates the project venv (where the ROS 2 Jazzy wheels and our `ros2`
# command live) and the colcon install space. Run scripts/setup.sh first.
_kneesim_root="$(cd "$(dirname "${BASH_SOURCE[0]:-${(%):-%x}}")/.." && pwd)"
if [ ! -f "$_kneesim_root/install/setup.sh" ]; then
  echo "kneesim: not set up yet; run $_kneesim_root/scripts/setup.sh" >&2
  return 1 2>/dev/null || exit 1
fi
export VIRTUAL_ENV="$_kneesim_root/.venv"
case ":$PATH:" in *":$VIRTUAL_ENV/bin:"*) ;; *) export PATH="$VIRTUAL_ENV/bin:$PATH" ;; esac
# The venv is the ament prefix of the ROS 2 wheels; the install space overlays it.
case ":${AMENT_PREFIX_PATH:-}:" in *":$VIRTUAL_ENV:"*) ;; *) export AMENT_PREFIX_PATH="$VIRTUAL_ENV${AMENT_PREFIX_PATH:+:$AMENT_PREFIX_PATH}" ;; esac
case ":${CMAKE_PREFIX_PATH:-}:" in *":$VIRTUAL_ENV:"*) ;; *) export CMAKE_PREFIX_PATH="$VIRTUAL_ENV${CMAKE_PREFIX_PATH:+:$CMAKE_PREFIX_PATH}" ;; esac
# colcon's setup scripts read unset variables: allow that even under `set -u`.
case $- in *u*) _kneesim_nounset=1; set +u ;; *) _kneesim_nounset= ;; esac
COLCON_CURRENT_PREFIX="$_kneesim_root/install" . "$_kneesim_root/install/setup.sh"
[ -n "$_kneesim_nounset" ] && set -u
unset _kneesim_nounset
export RMW_IMPLEMENTATION="${RMW_IMPLEMENTATION:-rmw_fastrtps_cpp}"
# Safe defaults on a shared network: discovery stays on this machine, and each user gets a
# DDS domain of their own (1-100 from the user id), so two users' rigs never see each other's
# nodes or take each other's goals. To run one lab across machines, export
# ROS_AUTOMATIC_DISCOVERY_RANGE=SUBNET and the same ROS_DOMAIN_ID on each before sourcing this.
export ROS_AUTOMATIC_DISCOVERY_RANGE="${ROS_AUTOMATIC_DISCOVERY_RANGE:-LOCALHOST}"
export ROS_DOMAIN_ID="${ROS_DOMAIN_ID:-$(( $(id -u) % 100 + 1 ))}"
# Service replies wait up to 5 s for a slowly discovered client (see the file).
export FASTRTPS_DEFAULT_PROFILES_FILE="${FASTRTPS_DEFAULT_PROFILES_FILE:-$_kneesim_root/config/fastdds_profiles.xml}"
unset _kneesim_root
