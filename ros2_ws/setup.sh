#!/usr/bin/env bash
# One-time (and idempotent) set-up of the workspace on a fresh Debian 12 + Python 3.11 machine:
#   1. .venv/ at the repository root with every Python package at the version of constraints.txt
#      (ROS 2 Kilted from PyPI wheels, numpy/scipy, hmmlearn, rosbags, ...);
#   2. this workspace's ament_python packages installed editable into it (console scripts in .venv);
#   3. the movement_interfaces messages generated with rosidl and installed into .venv, and the tf2_msgs and
#      hri_msgs messages this project publishes (not on PyPI; ros2_ws/interfaces);
#   4. the default DMP and HMM models trained on the LASA training demonstrations;
#   5. Debian's chromium and chromium-driver for the tag editor's browser test (root and apt needed; without
#      them that one test is skipped with the reason printed here).
# Each step is skipped when its inputs have not changed since it last succeeded, so a second run takes
# about a second. Safe to run again after a failure.
set -euo pipefail

ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
VENV="$ROOT/.venv"
PY="$VENV/bin/python"
STAMPS="$ROOT/ros2_ws/.stamps"
MODELS="$ROOT/ros2_ws/models"
mkdir -p "$STAMPS"

say() { printf '[setup] %s\n' "$*" >&2; }

hash_of() {  # hash_of FILE... : one digest over the named files' contents (missing files count as empty)
  for f in "$@"; do printf '%s\n' "$f"; cat "$f" 2>/dev/null || true; done | sha256sum | cut -d' ' -f1
}

up_to_date() { [ -f "$STAMPS/$1" ] && [ "$(cat "$STAMPS/$1")" = "$2" ]; }

# --- 1. virtual environment and pinned packages -------------------------------------------------------
PYTHON="${PYTHON:-python3}"
if ! "$PYTHON" -c 'import sys; sys.exit(0 if sys.version_info[:2] == (3, 11) else 1)' 2>/dev/null; then
  say "Python 3.11 is required (the ROS 2 wheels are built for it); set PYTHON=/path/to/python3.11"
  exit 1
fi
if [ ! -x "$PY" ]; then
  say "creating $VENV"
  "$PYTHON" -m venv "$VENV"
fi
touch "$VENV/COLCON_IGNORE"   # the venv holds ament packages of its own; colcon must not crawl it

deps_hash=$(hash_of "$ROOT/requirements.txt" "$ROOT/ros2_ws/requirements.txt" "$ROOT/ros2_ws/constraints.txt")
if ! up_to_date deps "$deps_hash"; then
  say "installing pinned Python packages (about a minute on an empty pip cache)"
  "$PY" -m pip install --disable-pip-version-check -q 'pip>=23' wheel
  "$PY" -m pip install --disable-pip-version-check -q -c "$ROOT/ros2_ws/constraints.txt" \
      -r "$ROOT/ros2_ws/requirements.txt"
  rm -f "$STAMPS/packages" "$STAMPS/interfaces"
  echo "$deps_hash" > "$STAMPS/deps"
fi

# --- 2. this workspace's Python packages, editable --------------------------------------------------
mapfile -t PY_PKGS < <(cd "$ROOT/src" && for d in */setup.py; do dirname "$d"; done | sort)
pkg_files=()
for p in "${PY_PKGS[@]}"; do pkg_files+=("$ROOT/src/$p/setup.py" "$ROOT/src/$p/setup.cfg" "$ROOT/src/$p/package.xml"); done
pkg_hash=$(hash_of "${pkg_files[@]}")
if ! up_to_date packages "$pkg_hash"; then
  say "installing workspace packages: ${PY_PKGS[*]}"
  args=()
  for p in "${PY_PKGS[@]}"; do args+=(-e "$ROOT/src/$p"); done
  "$PY" -m pip install --disable-pip-version-check -q --no-deps --no-build-isolation "${args[@]}"
  echo "$pkg_hash" > "$STAMPS/packages"
fi
# setup.cfg puts console scripts in lib/<pkg> (where `ros2 run` looks); the command line also goes on .venv/bin.
ln -sfn ../lib/movrec/movrec "$VENV/bin/movrec"

# --- 3. interface package (rosidl) -------------------------------------------------------------------
# The message wheels' exported CMake files name the wheel build machine's Python; point them at ours.
iface_files=("$ROOT/src/movement_interfaces/CMakeLists.txt" "$ROOT/src/movement_interfaces/package.xml"
             "$ROOT/ros2_ws/build_interfaces.sh")
while IFS= read -r f; do iface_files+=("$f"); done < <(find "$ROOT/src/movement_interfaces/msg" -name '*.msg' | sort)
iface_hash=$(hash_of "${iface_files[@]}")
if ! up_to_date interfaces "$iface_hash" || ! "$PY" -c 'import movement_interfaces.msg' 2>/dev/null; then
  say "generating and installing movement_interfaces"
  bash "$ROOT/ros2_ws/build_interfaces.sh" "$ROOT/src/movement_interfaces"
  echo "$iface_hash" > "$STAMPS/interfaces"
fi
# ROS 2 messages this project publishes that PyPI does not carry (tf2_msgs, hri_msgs): generated from their
# official definitions (ros2_ws/interfaces/README.md); a ROS 2 install has its own.
for dir in "$ROOT"/ros2_ws/interfaces/*/; do
  name="$(basename "$dir")"
  files=("$ROOT/ros2_ws/build_interfaces.sh")
  while IFS= read -r f; do files+=("$f"); done < <(find "$dir" -type f | sort)
  h=$(hash_of "${files[@]}")
  if ! up_to_date "iface-$name" "$h" || ! "$PY" -c "import $name.msg" 2>/dev/null; then
    say "generating and installing $name (not on PyPI)"
    bash "$ROOT/ros2_ws/build_interfaces.sh" "$dir"
    echo "$h" > "$STAMPS/iface-$name"
  fi
done

# --- 4. default models --------------------------------------------------------------------------------
# Retrained whenever the recognizer code or the shared core changes, so they always match the code. Data synthesis
# (src/movement_synthesis: make-bag, test fixtures) is not hashed: editing it retrains nothing.
model_src=()
while IFS= read -r f; do model_src+=("$f"); done < <(
  find "$ROOT/src/movement_common/movement_common" "$ROOT/src/dmp_recognizer/dmp_recognizer" \
       "$ROOT/src/hmm_recognizer/hmm_recognizer" -name '*.py' ! -name 'node.py' | sort)
model_hash=$(hash_of "${model_src[@]}")
if ! up_to_date models "$model_hash" || [ ! -f "$MODELS/dmp_default.npz" ] || [ ! -f "$MODELS/hmm_default.npz" ]; then
  say "training the default models on the LASA training demonstrations (demos 1-3)"
  mkdir -p "$MODELS"
  "$VENV/bin/movrec" train --recognizer dmp --config default --data lasa --split train --out "$MODELS/dmp_default.npz"
  "$VENV/bin/movrec" train --recognizer hmm --config default --data lasa --split train --out "$MODELS/hmm_default.npz"
  echo "$model_hash" > "$STAMPS/models"
fi
# --- 5. headless browser for the tag editor's end-to-end test ------------------------------------------
# Debian's packages only: nothing is downloaded at test time (Selenium is given /usr/bin/chromedriver).
if [ ! -x /usr/bin/chromedriver ] || [ ! -x /usr/bin/chromium ]; then
  if [ "$(id -u)" = 0 ] && command -v apt-get >/dev/null; then
    say "installing chromium and chromium-driver (Debian) for the tag editor's browser test"
    if ! { DEBIAN_FRONTEND=noninteractive apt-get update -qq && \
           DEBIAN_FRONTEND=noninteractive apt-get install -y -qq chromium chromium-driver; } >"$STAMPS/apt.log" 2>&1; then
      say "could not install chromium/chromium-driver (see $STAMPS/apt.log); tests/test_tag_editor_browser.py will be skipped"
    fi
  else
    say "chromium and chromium-driver are missing and this is not a root Debian shell; install them with"
    say "  sudo apt-get install chromium chromium-driver   (else tests/test_tag_editor_browser.py is skipped)"
  fi
fi
say "ready: $VENV"
