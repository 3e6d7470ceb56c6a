#!/bin/sh
# Regenerate the stored YADE (DEM) runs in validation/data/yade/.
#
#   validation/make_yade_runs.sh                  # the first stored runs (below), about 25 min
#   validation/make_yade_runs.sh r20              # only those whose bin starts with r20
#   validation/make_yade_runs.sh campaign         # the whole campaign, in order of value
#   validation/make_yade_runs.sh campaign-r27-15hz    # one subset of it (see SUBSETS)
#   validation/make_yade_runs.sh r27_15hz_gamma1.5    # one campaign run, by name
#   validation/make_yade_runs.sh stiffness        # the gravity-step stiffness runs (below)
#   validation/make_yade_runs.sh stiffness-r27    # one bin of them
#   validation/make_yade_runs.sh --list [SUBSET...]   # print the runs and their state
#
# First stored runs: two bins (R 27.5 mm, 1771 spheres, and R 20 mm, 675 spheres) of
# wheat-like spheres (d 5 mm, 1439 kg/m^3, friction 25 deg), each deposited once (seed 1)
# and measured at rest, then shaken at 30 Hz for 1.5 s at Gamma = 0.5, 1.5 and 3, then
# 0.15 s of rest: validation/data/yade/{r27,r20}_rest.h5, {r27,r20}_30hz_gamma{G}.h5.
#
# The campaign (validation/data/yade/campaign/, 3 s of shaking each, then 0.15 s of rest):
#   campaign-r27-15hz, campaign-r27-30hz, campaign-r27-60hz: the r27 bin at 15, 30, 60 Hz,
#       Gamma 0.5, 1, 1.5, 2, 3              -> r27_{F}hz_gamma{G}.h5
#   campaign-r20-30hz: the r20 bin at 30 Hz, same Gammas   -> r20_30hz_gamma{G}.h5
#   campaign-tall-30hz: a taller bed (scene wheat-bin-r27-tall.toml: R 27.5 mm, 4000
#       spheres, fill about 0.22 m) at 30 Hz, Gamma 1 and 2 -> tall_30hz_gamma{G}.h5,
#       its deposit tall_rest.h5
#   campaign-seeds: r27, 30 Hz, Gamma 1.5 from packings of seeds 2 and 3 (seed 1 is in
#       campaign-r27-30hz)                   -> r27_30hz_gamma1.5_seed{S}.h5,
#       their deposits r27_seed{S}_rest.h5
#   campaign-check: a bin outside the calibration (scene wheat-bin-r22-d4.toml: R 22.5 mm,
#       4 mm spheres) at 40 Hz, Gamma 1.2 and 2.5 -> r22d4_40hz_gamma{G}.h5, its deposit
#       r22d4_rest.h5 (predicted by the layered twin, validation/compaction_report.py)
# `campaign` runs them all in order of value (see CAMPAIGN below).
#
# Stiffness (validation/data/yade/stiffness/, `stiffness`, `stiffness-r27`): the r27 and
# r20 seed-1 packings settled to rest (0.1-1 s), gravity stepped up by 5 % for 0.15 s and
# back for 0.15 s (yade_scripts/stiffness.py) -> {r27,r20}_stiffness.h5, about 4 min each
#
# The work is done by validation/make_yade_runs.py (this script calls it with the same
# arguments; run it from the project's environment, where `sim` is installed): each run is
# a task on one of sim sweep's executors, one after the other by default, or
#   validation/make_yade_runs.sh campaign --executor local --workers 2
#   validation/make_yade_runs.sh campaign --executor dask --scheduler tcp://host:8786
# Every run is skipped when its output exists (FORCE=1 redoes it), writes to a temporary
# file moved into place only when it ends well (a stopped run leaves no partial .h5),
# and prints its wall time (also appended to $YADE_WORK/wall_times.tsv). A lock in
# $YADE_WORK refuses a second instance. Each bin/seed is deposited once
# into $YADE_WORK (default ${TMPDIR:-/tmp}/yade-campaign, kept between calls, not part
# of the repository) and every run of that bin/seed starts from that packing; deposits
# are bit-for-bit repeatable for a seed, so a lost packing is simply made again.
#
# Environment:
#   YADE_RUNNER   default /usr/bin/python3 (opens no TCP ports); "yade -n -x" for the launcher
#   YADE_WORK     folder of the kept packings (see above)
#   YADE_CPUS     pin every job to these CPUs (taskset -c), e.g. YADE_CPUS=1
#   YADE_STOP_AT  start no new run after this time (ISO format, e.g. "2026-12-14T00:20")
#   FORCE=1       redo runs whose output exists
# Runs are single-threaded and niced (the machine is shared).
set -eu
cd "$(dirname "$0")/.."
# the interpreter that has `sim`: SIM_PYTHON, else the project's environment when it is in
# the checkout and none is active, else the python3 on PATH
PY=${SIM_PYTHON:-python3}
if [ -z "${SIM_PYTHON:-}" ] && [ -z "${VIRTUAL_ENV:-}" ] && [ -x .venv/bin/python ]; then PY=.venv/bin/python; fi
exec "$PY" validation/make_yade_runs.py "$@"
