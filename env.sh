# shellcheck shell=bash
# Source me (from any directory): `source /path/to/repo/env.sh`.
# Activates .venv, sets the ROS underlay (the venv root, see
# /work/shared/ros2-from-pypi.md), sources the colcon install/ overlay, puts every
# install/<pkg>/lib/<pkg>/ on PATH, and makes the editable src/ tree win on sys.path.
# Safe under `set -eu` in the caller; never exits the calling shell.

if [ -z "${BASH_SOURCE[0]:-}" ]; then
    echo 'env.sh: source it from bash' >&2
    return 1 2>/dev/null || exit 1
fi

HIS_REPO="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
export HIS_REPO

_his_env() {
    local venv="$HIS_REPO/.venv"
    if [ ! -f "$venv/bin/activate" ]; then
        echo "env.sh: no $venv yet; run 'make setup' in $HIS_REPO" >&2
        return 1
    fi
    # shellcheck disable=SC1091
    VIRTUAL_ENV_DISABLE_PROMPT="${VIRTUAL_ENV_DISABLE_PROMPT:-1}" . "$venv/bin/activate"

    # Underlay: the wheels install their share/, lib/ and CMake configs into the venv root.
    local p
    case ":${AMENT_PREFIX_PATH:-}:" in *":$venv:"*) ;; *)
        AMENT_PREFIX_PATH="$venv${AMENT_PREFIX_PATH:+:$AMENT_PREFIX_PATH}" ;; esac
    case ":${CMAKE_PREFIX_PATH:-}:" in *":$venv:"*) ;; *)
        CMAKE_PREFIX_PATH="$venv${CMAKE_PREFIX_PATH:+:$CMAKE_PREFIX_PATH}" ;; esac
    export AMENT_PREFIX_PATH CMAKE_PREFIX_PATH

    if [ -f "$HIS_REPO/install/setup.bash" ]; then
        # The colcon scripts read unset variables: relax -u while sourcing them.
        local had_u=0
        case $- in *u*) had_u=1; set +u ;; esac
        # shellcheck disable=SC1091
        COLCON_CURRENT_PREFIX="$HIS_REPO/install" . "$HIS_REPO/install/setup.bash"
        [ "$had_u" = 1 ] && set -u
        # Node executables (installed the ROS way into lib/<pkg>/) run directly.
        for p in "$HIS_REPO"/install/*/lib/*/; do
            [ -d "$p" ] || continue
            p="${p%/}"
            [ "$(basename "$p")" = "$(basename "$(dirname "$(dirname "$p")")")" ] || continue
            case ":$PATH:" in *":$p:"*) ;; *) PATH="$PATH:$p" ;; esac
        done
        export PATH
    else
        echo "env.sh: no $HIS_REPO/install yet; run 'make setup' in $HIS_REPO" >&2
    fi

    # The editable source tree must win over the colcon-installed copy of his.
    local src="$HIS_REPO/src"
    PYTHONPATH="$src:$(printf '%s' "${PYTHONPATH:-}" | tr ':' '\n' | grep -vxF "$src" | paste -sd: -)"
    export PYTHONPATH

    # colcon's scripts leave a trailing ':' when a variable was empty; an empty entry
    # means the current directory (LD_LIBRARY_PATH, PYTHONPATH): drop empty entries.
    local v val
    for v in LD_LIBRARY_PATH PYTHONPATH PATH AMENT_PREFIX_PATH CMAKE_PREFIX_PATH; do
        val="${!v:-}"
        [ -n "$val" ] || continue
        val="$(printf '%s' "$val" | tr ':' '\n' | grep -v '^$' | paste -sd: -)"
        printf -v "$v" '%s' "$val"
        export "${v?}"
    done
    return 0
}
_his_env || true
unset -f _his_env
