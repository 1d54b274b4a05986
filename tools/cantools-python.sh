# Sourced by tools/*.sh before `cmake --preset ...`: the presets take FJ_PYTHON from .venv (the C
# tests' vectors, a scenario's settings as C, the LCM types are made with it at build time). When
# .venv is not set up yet, FJ_PRESET_ARGS points FJ_PYTHON at a python3 on PATH that has cantools
# (the protocol's test tools read the DBC with it) instead.
FJ_PRESET_ARGS=()
if ! { [ -x .venv/bin/python ] && .venv/bin/python -c 'import cantools' >/dev/null 2>&1; }; then
  for py in python3 python; do
    if command -v "$py" >/dev/null 2>&1 && "$py" -c 'import cantools' >/dev/null 2>&1; then
      FJ_PRESET_ARGS=("-DFJ_PYTHON=$(command -v "$py")")
      break
    fi
  done
fi
