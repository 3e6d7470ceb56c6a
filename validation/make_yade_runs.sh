#!/bin/sh
# Regenerate the stored YADE (DEM) runs in validation/data/yade/.
#
#   validation/make_yade_runs.sh            # all runs, one at a time (about 25 min)
#   validation/make_yade_runs.sh r20        # only the runs whose name starts with r20
#
# Two bins (R 27.5 mm, ~1780 spheres, and R 20 mm, ~680 spheres) of wheat-like spheres
# (d 5 mm, 1439 kg/m^3, friction 25 deg), each deposited once (seed 1) and measured at
# rest, then shaken at 30 Hz for 1.5 s at Gamma = 0.5, 1.5 and 3, then 0.15 s of rest.
# Runs are single-threaded and niced (the machine is shared); set YADE_RUNNER to use the
# yade launcher instead of Debian's python3 (which opens no TCP ports):
#   YADE_RUNNER="yade -n -x" validation/make_yade_runs.sh
set -eu
cd "$(dirname "$0")/.."
OUT=validation/data/yade
RUNNER=${YADE_RUNNER:-/usr/bin/python3}
ONLY=${1:-}
WORK=$(mktemp -d)
trap 'rm -rf "$WORK"' EXIT
mkdir -p "$OUT"

# YADE runs on Debian's Python: it must not see the project's virtual environment
# (IPython adds $VIRTUAL_ENV's site-packages, whose scipy fails beside Debian's numpy)
if [ -n "${VIRTUAL_ENV:-}" ]; then
    PATH=$(printf '%s' "$PATH" | tr ':' '\n' | grep -vx "$VIRTUAL_ENV/bin" | paste -sd: -)
fi
run() {
    env -u VIRTUAL_ENV -u VIRTUAL_ENV_PROMPT -u PYTHONPATH -u PYTHONHOME -u PYTHONSTARTUP \
        -u PYTHONUSERBASE PYTHONNOUSERSITE=1 PATH="$PATH" OMP_NUM_THREADS=1 nice -n 10 $RUNNER "$@"
}

for BIN in r27 r20; do
    case "$BIN" in "$ONLY"*) ;; *) continue ;; esac
    SCENE=yade_scripts/scenes/wheat-bin-$BIN.toml
    PACK=$WORK/$BIN.yade.gz
    echo "== $BIN: deposit" >&2
    run yade_scripts/deposit.py --scene "$SCENE" --out "$PACK" --history "$OUT/${BIN}_rest.h5"
    for G in 0.5 1.5 3; do
        echo "== $BIN: 30 Hz, Gamma $G" >&2
        run yade_scripts/vibrate.py "$PACK" --scene "$SCENE" --gamma "$G" \
            --history "$OUT/${BIN}_30hz_gamma$G.h5"
    done
done
