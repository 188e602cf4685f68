#!/usr/bin/env bash
# Idempotent set-up of the JumpER workspace, from nothing to a built ros2_ws:
#   1. check the prerequisites (python3.11 with venv and headers, cmake, g++), one clear line if one is missing
#   2. .venv/ with every package of requirements/lock.txt (real ROS 2 Jazzy from the ros-jazzy-* wheels, colcon,
#      mujoco, torch CPU, onnxruntime, ...), plus the two fixes the wheels need to build interface packages
#   3. the venv as a colcon underlay (local_setup.*), so `source ros2_ws/install/setup.bash` alone prepares a shell
#   4. jumper_dev.pth (pure cores importable in a plain venv) and jumper_train as an editable install
#   5. colcon build --symlink-install of ros2_ws/ (jumper_msgs, jumper_sim, jumper_policy)
# Every step is keyed on a stamp (hash of what it depends on), so a second run only checks hashes: seconds.
set -euo pipefail

ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
VENV="$ROOT/.venv"
STAMPS="$VENV/.jumper_stamps"
LOCK_FILE="$ROOT/requirements/lock.txt"
PYTHON="${JUMPER_PYTHON:-python3.11}"

die() { echo "bootstrap: ERROR: $*" >&2; exit 1; }
log() { echo "bootstrap: $*"; }
sha() { sha256sum | cut -c1-16; }

# --- 1. prerequisites ------------------------------------------------------------------------------------------
command -v "$PYTHON" >/dev/null 2>&1 \
  || die "missing prerequisite: $PYTHON (Python 3.11; Debian/Ubuntu: apt-get install python3.11 python3.11-venv python3.11-dev)"
"$PYTHON" -c 'import sys; sys.exit(sys.version_info[:2] != (3, 11))' \
  || die "missing prerequisite: $PYTHON is $("$PYTHON" -c 'import sys; print(sys.version.split()[0])'), the ros-jazzy wheels need Python 3.11"
"$PYTHON" -c 'import venv, ensurepip' >/dev/null 2>&1 \
  || die "missing prerequisite: the venv/ensurepip module of $PYTHON (Debian/Ubuntu: apt-get install python3.11-venv)"
"$PYTHON" -c 'import os, sys, sysconfig; sys.exit(not os.path.isfile(os.path.join(sysconfig.get_paths()["include"], "Python.h")))' \
  || die "missing prerequisite: Python 3.11 headers (Python.h) for $PYTHON (Debian/Ubuntu: apt-get install python3.11-dev)"
command -v cmake >/dev/null 2>&1 || die "missing prerequisite: cmake (Debian/Ubuntu: apt-get install cmake)"
command -v g++ >/dev/null 2>&1 || die "missing prerequisite: g++ (Debian/Ubuntu: apt-get install g++)"
[[ -f "$LOCK_FILE" ]] || die "missing $LOCK_FILE (is this a complete checkout?)"

# Several shells (make test in two terminals, CI) may set up the same checkout at once: serialise them, or two
# pip installs or colcon builds write over each other.
mkdir -p "$ROOT/ros2_ws"
exec 9>"$ROOT/ros2_ws/.bootstrap.lock"
if command -v flock >/dev/null 2>&1; then
  flock 9
fi

# --- 2. venv and pinned packages -------------------------------------------------------------------------------
if [[ ! -x "$VENV/bin/python" ]]; then
  log "creating $VENV with $PYTHON"
  "$PYTHON" -m venv "$VENV"
fi
"$VENV/bin/python" -c 'import sys; sys.exit(sys.version_info[:2] != (3, 11))' 2>/dev/null \
  || die "$VENV/bin/python does not run Python 3.11 (a venv left from another interpreter?); remove $VENV and run again"
VPY="$VENV/bin/python"
mkdir -p "$STAMPS"

LOCK_HASH="$(sha <"$LOCK_FILE")"
if [[ ! -e "$STAMPS/lock-$LOCK_HASH" ]]; then
  log "installing the pinned packages of requirements/lock.txt into .venv (1-2 minutes the first time)"
  # This machine kind's pip configuration names local index folders that do not all exist; pip warns once per
  # package and folder. Drop those lines, keep everything else (errors included).
  set +e
  "$VPY" -m pip install --no-input --quiet --progress-bar off -r "$LOCK_FILE" 2>&1 \
    | grep -v "^WARNING: Location 'file:.*' is ignored: it is neither a file nor a directory"
  pip_rc=${PIPESTATUS[0]}
  set -e
  [[ $pip_rc -eq 0 ]] || die "pip install -r requirements/lock.txt failed (see pip's message above)"
  # A complete lock installs exactly itself; anything extra came in unpinned.
  "$VPY" "$ROOT/scripts/freeze_lock.py" --check \
    || log "WARNING: .venv differs from requirements/lock.txt (lines above); pin new packages in the lock"
  rm -f "$STAMPS"/lock-* "$STAMPS"/cmake-fix-*
  touch "$STAMPS/lock-$LOCK_HASH"
fi

# Fix 2: the wheels' exported CMake files name the build machine's Python and numpy include dirs. Re-done after
# every install from the lock, because a reinstall brings the wheels' original files back.
if [[ ! -e "$STAMPS/cmake-fix-$LOCK_HASH" ]]; then
  "$VPY" "$ROOT/scripts/fix_cmake_exports.py" "$VENV" || die "rewriting the ROS wheels' CMake include paths failed"
  touch "$STAMPS/cmake-fix-$LOCK_HASH"
fi

# --- 3. the venv as a colcon underlay --------------------------------------------------------------------------
# colcon chains every prefix of AMENT_PREFIX_PATH that has a local_setup.<shell> into install/setup.<shell>.
# The wheels ship none, so write one: PATH (venv python, colcon) and the prefix paths ament and CMake search.
write_local_setup() {
  local target="$1" content
  content="$(cat <<EOF
# Generated by scripts/bootstrap.sh: makes this venv a ROS 2 underlay. colcon's install/setup.* sources it.
_jumper_venv="$VENV"
case ":\${PATH:-}:" in *":\$_jumper_venv/bin:"*) ;; *) export PATH="\$_jumper_venv/bin\${PATH:+:\$PATH}" ;; esac
case ":\${AMENT_PREFIX_PATH:-}:" in *":\$_jumper_venv:"*) ;; *) export AMENT_PREFIX_PATH="\$_jumper_venv\${AMENT_PREFIX_PATH:+:\$AMENT_PREFIX_PATH}" ;; esac
case ":\${CMAKE_PREFIX_PATH:-}:" in *":\$_jumper_venv:"*) ;; *) export CMAKE_PREFIX_PATH="\$_jumper_venv\${CMAKE_PREFIX_PATH:+:\$CMAKE_PREFIX_PATH}" ;; esac
export VIRTUAL_ENV="\$_jumper_venv"
unset _jumper_venv
EOF
)"
  if [[ ! -f "$target" ]] || [[ "$(cat "$target")" != "$content" ]]; then
    printf '%s\n' "$content" >"$target"
  fi
}
for shell_ext in sh bash zsh; do
  write_local_setup "$VENV/local_setup.$shell_ext"
done

# --- 4. pure cores importable in the plain venv; jumper_train editable -----------------------------------------
SITE="$("$VPY" -c 'import sysconfig; print(sysconfig.get_paths()["purelib"])')"
PTH_CONTENT="$(printf '%s\n' "$ROOT/jumper_sim" "$ROOT/jumper_policy")"
if [[ ! -f "$SITE/jumper_dev.pth" ]] || [[ "$(cat "$SITE/jumper_dev.pth")" != "$PTH_CONTENT" ]]; then
  printf '%s\n' "$PTH_CONTENT" >"$SITE/jumper_dev.pth"
fi

if [[ -f "$ROOT/jumper_train/pyproject.toml" ]]; then
  TRAIN_HASH="$(find "$ROOT/jumper_train" -maxdepth 1 \( -name pyproject.toml -o -name setup.cfg -o -name setup.py \) \
    -print0 | sort -z | xargs -0 cat | sha)"
  if [[ ! -e "$STAMPS/train-$TRAIN_HASH" ]]; then
    log "installing jumper_train (editable, its dependencies come from the lock)"
    # No build isolation: the build backend is the venv's pinned setuptools, so nothing is fetched.
    "$VPY" -m pip install --no-input --quiet --no-deps --no-build-isolation -e "$ROOT/jumper_train" \
      || die "pip install -e jumper_train failed (see pip's message above)"
    rm -f "$STAMPS"/train-*
    touch "$STAMPS/train-$TRAIN_HASH"
  fi
else
  log "jumper_train/pyproject.toml not there yet: skipping the jumper_train install"
fi

# --- 5. colcon build -------------------------------------------------------------------------------------------
for pkg in jumper_msgs jumper_sim jumper_policy; do
  [[ -d "$ROOT/$pkg" ]] || die "missing package directory $pkg/ (is this a complete checkout?)"
  link="$ROOT/ros2_ws/src/$pkg"
  if [[ ! -L "$link" ]] || [[ "$(readlink "$link")" != "../../$pkg" ]]; then
    mkdir -p "$ROOT/ros2_ws/src"
    rm -rf "$link"
    ln -s "../../$pkg" "$link"
  fi
done

# What a build depends on. With --symlink-install the Python sources and the data files are symlinked, so editing
# them needs no rebuild. Adding or removing a top-level Python package or a data file that setup.py globs does
# (hence the names of those files), and so does any change to the interfaces, the packaging files, the venv or
# this script.
build_inputs() {
  cd "$ROOT"
  echo "lock $LOCK_HASH"
  sha256sum scripts/bootstrap.sh
  find jumper_msgs -type f -not -path '*/__pycache__/*' -print0 | sort -z | xargs -0 sha256sum
  for pkg in jumper_sim jumper_policy; do
    sha256sum "$pkg/package.xml" "$pkg/setup.py" "$pkg/setup.cfg" "$pkg/resource/$pkg"
    find "$pkg" -maxdepth 2 -name __init__.py | sort
  done
  [[ -d config ]] && find config -maxdepth 1 -name '*.yaml' | sort
  [[ -d models/go2 ]] && find models/go2 -maxdepth 1 -type f | sort
  [[ -d models/policies ]] && find models/policies \( -name '*.onnx' -o -name card.json \) | sort
  true
}
BUILD_HASH="$(build_inputs | sha)"
BUILD_STAMP="$ROOT/ros2_ws/install/.jumper_build-$BUILD_HASH"
# --symlink-install links install/ into build/: a build/ removed by hand leaves install/ dangling, so the stamp
# only counts while the links it depends on resolve.
build_intact() {
  local ws="$ROOT/ros2_ws"
  [[ -e "$BUILD_STAMP" && -e "$ws/install/setup.bash" && -e "$ws/install/jumper_msgs/share/jumper_msgs/package.xml" \
     && -e "$ws/install/jumper_sim/share/jumper_sim/package.xml" \
     && -e "$ws/install/jumper_policy/share/jumper_policy/package.xml" ]]
}
if ! build_intact; then
  log "colcon build --symlink-install in ros2_ws/"
  (
    cd "$ROOT/ros2_ws"
    # colcon's setup files reference unset variables; the underlay must be on the prefix paths while building,
    # or colcon does not chain it into install/setup.bash.
    set +u
    # shellcheck disable=SC1091
    source "$VENV/local_setup.bash"
    "$VENV/bin/colcon" build --symlink-install \
      --cmake-args -DPython3_EXECUTABLE="$VPY" -DBUILD_TESTING=OFF
  ) || die "colcon build of ros2_ws failed (per-package logs in ros2_ws/log/latest_build/)"
  rm -f "$ROOT"/ros2_ws/install/.jumper_build-*
  touch "$BUILD_STAMP"
fi
log "ready (source ros2_ws/install/setup.bash to use it in a shell)"
