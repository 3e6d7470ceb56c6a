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
# Every run is skipped when its output exists (FORCE=1 redoes it), writes to a temporary
# file moved into place only when it ends well (a stopped run leaves no partial .h5),
# and prints its wall time (also appended to $YADE_WORK/wall_times.tsv). Runs go one at a
# time (a lock in $YADE_WORK refuses a second instance). Each bin/seed is deposited once
# into $YADE_WORK (default ${TMPDIR:-/tmp}/yade-campaign, kept between calls, not part
# of the repository) and every run of that bin/seed starts from that packing; deposits
# are bit-for-bit repeatable for a seed, so a lost packing is simply made again.
#
# Environment:
#   YADE_RUNNER   default /usr/bin/python3 (opens no TCP ports); "yade -n -x" for the launcher
#   YADE_WORK     folder of the kept packings (see above)
#   YADE_CPUS     pin every job to these CPUs (taskset -c), e.g. YADE_CPUS=1
#   YADE_STOP_AT  start no new run after this time (anything `date -d` reads,
#                 e.g. "2026-12-14 00:20"); the running one finishes
#   FORCE=1       redo runs whose output exists
# Runs are single-threaded and niced (the machine is shared).
set -eu
cd "$(dirname "$0")/.."
OUT=validation/data/yade
CAMP=$OUT/campaign
RUNNER=${YADE_RUNNER:-/usr/bin/python3}
WORK=${YADE_WORK:-${TMPDIR:-/tmp}/yade-campaign}
FORCE=${FORCE:-}
SCENES=yade_scripts/scenes
GAMMAS="0.5 1 1.5 2 3"
SUBSETS="campaign-r27-15hz campaign-r27-30hz campaign-r27-60hz campaign-r20-30hz campaign-tall-30hz campaign-seeds campaign-check"
# the campaign in order of value: the frequency pair at Gamma 1.5 (with 30 Hz from the
# first subset), 30 Hz Gamma 1 and 2, the other Gammas at 15 and 60 Hz, then the rest
CAMPAIGN="r27_15hz_gamma1.5 r27_60hz_gamma1.5 r27_30hz_gamma1 r27_30hz_gamma2
r27_15hz_gamma0.5 r27_60hz_gamma0.5 r27_15hz_gamma1 r27_60hz_gamma1
r27_15hz_gamma2 r27_60hz_gamma2 r27_15hz_gamma3 r27_60hz_gamma3
r27_30hz_gamma1.5 r27_30hz_gamma0.5 r27_30hz_gamma3
r27_30hz_gamma1.5_seed2 r27_30hz_gamma1.5_seed3
r20_30hz_gamma0.5 r20_30hz_gamma1 r20_30hz_gamma1.5 r20_30hz_gamma2 r20_30hz_gamma3
tall_30hz_gamma1 tall_30hz_gamma2
r22d4_40hz_gamma1.2 r22d4_40hz_gamma2.5"
CAMPAIGN_DURATION=3

mkdir -p "$OUT" "$CAMP" "$WORK"

# YADE runs on Debian's Python: it must not see the project's virtual environment
# (IPython adds $VIRTUAL_ENV's site-packages, whose scipy fails beside Debian's numpy)
if [ -n "${VIRTUAL_ENV:-}" ]; then
    PATH=$(printf '%s' "$PATH" | tr ':' '\n' | grep -vx "$VIRTUAL_ENV/bin" | paste -sd: -)
fi
PIN=
if [ -n "${YADE_CPUS:-}" ]; then PIN="taskset -c $YADE_CPUS"; fi
run() {
    env -u VIRTUAL_ENV -u VIRTUAL_ENV_PROMPT -u PYTHONPATH -u PYTHONHOME -u PYTHONSTARTUP \
        -u PYTHONUSERBASE PYTHONNOUSERSITE=1 PATH="$PATH" OMP_NUM_THREADS=1 $PIN nice -n 10 $RUNNER "$@"
}

STOP_EPOCH=
if [ -n "${YADE_STOP_AT:-}" ]; then STOP_EPOCH=$(date -d "$YADE_STOP_AT" +%s); fi
late() {
    [ -n "$STOP_EPOCH" ] && [ "$(date +%s)" -ge "$STOP_EPOCH" ]
}

# timed NAME OUTPUT COMMAND...: run COMMAND (which writes $TMPOUT), then move $TMPOUT to
# OUTPUT; skip when OUTPUT exists; print the wall time
timed() {
    name=$1 output=$2
    shift 2
    if [ -e "$output" ] && [ -z "$FORCE" ]; then
        echo "== $name: $output exists, skipped" >&2
        return 0
    fi
    if late; then
        echo "== $name: not started (YADE_STOP_AT $YADE_STOP_AT passed)" >&2
        STOPPED=1
        return 0
    fi
    echo "== $name: started $(date '+%F %T')" >&2
    t0=$(date +%s)
    rm -f "$TMPOUT"
    if ! "$@"; then
        echo "== $name: FAILED after $(( $(date +%s) - t0 )) s (nothing written)" >&2
        FAILED="$FAILED $name"
        rm -f "$TMPOUT"
        return 0
    fi
    mv "$TMPOUT" "$output"
    wall=$(( $(date +%s) - t0 ))
    echo "== $name: $output written, $wall s wall" >&2
    printf '%s\t%s\t%s\t%s\n' "$(date '+%F %T')" "$name" "$output" "$wall" >> "$WORK/wall_times.tsv"
}

# packing SCENE_BIN SEED REST: the deposited packing of a bin/seed, $WORK/..., in $PACK;
# deposited when it or its rest history REST is missing (or FORCE); a REST that exists is
# left alone (the history of a new deposit then goes to $WORK)
packing() {
    bin=$1 seed=$2 rest=$3
    PACK=$WORK/${bin}_seed$seed.yade.gz
    if [ -e "$PACK" ] && [ -e "$rest" ] && [ -z "$FORCE" ]; then return 0; fi
    hist=$rest
    if [ -e "$rest" ] && [ -z "$FORCE" ]; then hist=$WORK/${bin}_seed${seed}_rest.h5; fi
    scene=$SCENES/wheat-bin-$bin.toml
    set --
    if [ "$seed" != 1 ]; then set -- --set "dem.seed=$seed"; fi
    echo "== $bin seed $seed: deposit started $(date '+%F %T')" >&2
    t0=$(date +%s)
    rm -f "$WORK/part.yade.gz" "$WORK/part_rest.h5"
    run yade_scripts/deposit.py --scene "$scene" "$@" --out "$WORK/part.yade.gz" \
        --history "$WORK/part_rest.h5"
    mv "$WORK/part_rest.h5" "$hist"
    mv "$WORK/part.yade.gz" "$PACK"
    wall=$(( $(date +%s) - t0 ))
    echo "== $bin seed $seed: deposit, $PACK and $hist written, $wall s wall" >&2
    printf '%s\t%s\t%s\t%s\n' "$(date '+%F %T')" "${bin}_seed${seed}_deposit" "$hist" "$wall" \
        >> "$WORK/wall_times.tsv"
}

# the first stored runs (1.5 s at 30 Hz), as before
stored() {
    prefix=$1
    for BIN in r27 r20; do
        case "$BIN" in "$prefix"*) ;; *) continue ;; esac
        SCENE=$SCENES/wheat-bin-$BIN.toml
        packing "$BIN" 1 "$OUT/${BIN}_rest.h5"
        for G in 0.5 1.5 3; do
            TMPOUT=$WORK/part.h5
            timed "$BIN: 30 Hz, Gamma $G" "$OUT/${BIN}_30hz_gamma$G.h5" \
                run yade_scripts/vibrate.py "$PACK" --scene "$SCENE" --gamma "$G" \
                --history "$TMPOUT"
        done
    done
}

# the stiffness runs (a gravity step) of the bins whose name starts with $1
STIFF=$OUT/stiffness
stiffness() {
    prefix=$1
    mkdir -p "$STIFF"
    for BIN in r27 r20; do
        case "$BIN" in "$prefix"*) ;; *) continue ;; esac
        packing "$BIN" 1 "$OUT/${BIN}_rest.h5"
        TMPOUT=$WORK/part.h5
        timed "$BIN: stiffness, gravity step 5 %" "$STIFF/${BIN}_stiffness.h5" \
            run yade_scripts/stiffness.py "$PACK" --scene "$SCENES/wheat-bin-$BIN.toml" \
            --history "$TMPOUT"
    done
}

# parse a campaign run name: BIN_{F}hz_gamma{G}[_seed{S}]
parse() {
    BIN=${1%%_*}
    tail=${1#*_}
    F=${tail%%hz_*}
    G=${tail#*hz_gamma}
    G=${G%%_*}
    SEED=1
    case "$1" in *_seed*) SEED=${1##*_seed} ;; esac
    case "$BIN" in r27|r20|tall|r22d4) ;; *) echo "unknown campaign run $1" >&2; exit 2 ;; esac
}

campaign_run() {
    parse "$1"
    case "$BIN" in tall) scene_bin=r27-tall ;; r22d4) scene_bin=r22-d4 ;; *) scene_bin=$BIN ;; esac
    # rest histories of new bins/seeds are stored; r27/r20 seed 1 is the stored *_rest.h5
    if [ "$SEED" = 1 ] && [ "$BIN" != tall ] && [ "$BIN" != r22d4 ]; then
        rest=$WORK/${scene_bin}_seed1_rest.h5
    elif [ "$BIN" = tall ] || [ "$BIN" = r22d4 ]; then
        rest=$CAMP/${BIN}_rest.h5
    else
        rest=$CAMP/${BIN}_seed${SEED}_rest.h5
    fi
    output=$CAMP/$1.h5
    if [ -e "$output" ] && [ -z "$FORCE" ]; then
        echo "== $1: $output exists, skipped" >&2
        return 0
    fi
    if late; then
        echo "== $1: not started (YADE_STOP_AT $YADE_STOP_AT passed)" >&2
        STOPPED=1
        return 0
    fi
    packing "$scene_bin" "$SEED" "$rest"
    TMPOUT=$WORK/part.h5
    timed "$1: $BIN, $F Hz, Gamma $G, ${CAMPAIGN_DURATION} s, seed $SEED" "$output" \
        run yade_scripts/vibrate.py "$PACK" --scene "$SCENES/wheat-bin-$scene_bin.toml" \
        --frequency "$F" --gamma "$G" --duration "$CAMPAIGN_DURATION" --history "$TMPOUT"
}

# the runs of one selector (a subset name, `campaign`, or a run name)
select_runs() {
    case "$1" in
        campaign) echo "$CAMPAIGN" ;;
        campaign-r27-15hz | campaign-r27-30hz | campaign-r27-60hz | campaign-r20-30hz)
            b=${1#campaign-}; b=${b%-*}; f=${1##*-}
            for g in $GAMMAS; do echo "${b}_${f}_gamma$g"; done ;;
        campaign-tall-30hz) echo "tall_30hz_gamma1 tall_30hz_gamma2" ;;
        campaign-seeds) echo "r27_30hz_gamma1.5_seed2 r27_30hz_gamma1.5_seed3" ;;
        campaign-check) echo "r22d4_40hz_gamma1.2 r22d4_40hz_gamma2.5" ;;
        *hz_gamma*) echo "$1" ;;
        *) echo "unknown selector $1 (a bin prefix, campaign, $SUBSETS, or a run name)" >&2
           exit 2 ;;
    esac
}

if [ "${1:-}" = --list ]; then
    shift
    [ $# -gt 0 ] || set -- campaign
    for sel in "$@"; do
        case "$sel" in
            stiffness | stiffness-*)
                pre=${sel#stiffness}; pre=${pre#-}
                for b in r27 r20; do
                    case "$b" in "$pre"*) ;; *) continue ;; esac
                    f=$OUT/stiffness/${b}_stiffness.h5
                    if [ -e "$f" ]; then echo "done  ${b}_stiffness"; else echo "to do ${b}_stiffness"; fi
                done
                continue ;;
        esac
        for r in $(select_runs "$sel"); do
            if [ -e "$CAMP/$r.h5" ]; then echo "done  $r"; else echo "to do $r"; fi
        done
    done
    exit 0
fi

# one instance at a time: the runs share $WORK and the machine
exec 9>"$WORK/lock"
if ! flock -n 9; then
    echo "make_yade_runs.sh: another instance is running (lock $WORK/lock)" >&2
    exit 1
fi

STOPPED=
FAILED=
if [ $# -eq 0 ]; then set -- ""; fi
for sel in "$@"; do
    case "$sel" in
        campaign*|*hz_gamma*)
            for r in $(select_runs "$sel"); do campaign_run "$r"; done ;;
        stiffness) stiffness "" ;;
        stiffness-*) stiffness "${sel#stiffness-}" ;;
        *) stored "$sel" ;;
    esac
done
if [ -n "$STOPPED" ]; then echo "== stopped at $(date '+%F %T'): YADE_STOP_AT passed" >&2; fi
if [ -n "$FAILED" ]; then echo "== failed:$FAILED" >&2; exit 1; fi
