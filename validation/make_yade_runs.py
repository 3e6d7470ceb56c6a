"""Regenerate the stored YADE (DEM) runs, each run a task on one of sim sweep's executors.

    python3 validation/make_yade_runs.py campaign                     # one after the other
    python3 validation/make_yade_runs.py campaign --executor local --workers 2
    python3 validation/make_yade_runs.py campaign --executor dask --scheduler tcp://host:8786
    python3 validation/make_yade_runs.py --list campaign-check
    python3 validation/make_yade_runs.py r27                          # the first stored runs of r27
    python3 validation/make_yade_runs.py stiffness-r20

Selectors as ``make_yade_runs.sh`` (which calls this): a bin prefix (``r27``, ``r20``: the
first stored runs, 1.5 s at 30 Hz, Gamma 0.5, 1.5, 3), ``campaign`` or a subset of it
(``campaign-r27-15hz`` ...), a campaign run by name (``r27_15hz_gamma1.5``), ``stiffness``
or ``stiffness-BIN``. The runs and files are listed in ``validation/data/yade/README.md``.

Two phases, each a set of independent tasks: the deposits the selected runs need (one per
bin and seed, kept in ``YADE_WORK`` and reused), then the runs themselves from those
packings. On a Dask cluster the workers need Debian's ``yade`` and a shared file system
holding the checkout, ``YADE_WORK`` and the output folder. Every run is skipped when its
output exists (``--force`` or ``FORCE=1`` redoes it); it writes a temporary file that is
moved into place only when the run ends well, so a run that fails or whose worker is
killed leaves nothing partial (and, on a pool, is retried); its wall time goes to
``YADE_WORK/wall_times.tsv``.

Environment (as the shell script): ``YADE_RUNNER`` (default ``/usr/bin/python3``; ``yade -n
-x`` for the launcher), ``YADE_WORK`` (default ``$TMPDIR/yade-campaign``), ``YADE_CPUS``
(pin to these CPUs with taskset), ``YADE_STOP_AT`` (start no new task after this time,
ISO format), ``FORCE=1``. YADE runs on Debian's Python, in an environment that cannot see
the project's virtual environment.
"""

import argparse
import datetime
import os
import shlex
import sys
import tempfile

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
DATA = os.path.join(ROOT, "validation", "data", "yade")
SCENES = os.path.join("yade_scripts", "scenes")
GAMMAS = ("0.5", "1", "1.5", "2", "3")
FIRST_GAMMAS = ("0.5", "1.5", "3")
SUBSETS = {
    "campaign-r27-15hz": [f"r27_15hz_gamma{g}" for g in GAMMAS],
    "campaign-r27-30hz": [f"r27_30hz_gamma{g}" for g in GAMMAS],
    "campaign-r27-60hz": [f"r27_60hz_gamma{g}" for g in GAMMAS],
    "campaign-r20-30hz": [f"r20_30hz_gamma{g}" for g in GAMMAS],
    "campaign-tall-30hz": ["tall_30hz_gamma1", "tall_30hz_gamma2"],
    "campaign-seeds": ["r27_30hz_gamma1.5_seed2", "r27_30hz_gamma1.5_seed3"],
    "campaign-check": ["r22d4_40hz_gamma1.2", "r22d4_40hz_gamma2.5"],
}
#: the campaign in order of value (the frequency pair at Gamma 1.5 first)
CAMPAIGN = """r27_15hz_gamma1.5 r27_60hz_gamma1.5 r27_30hz_gamma1 r27_30hz_gamma2
r27_15hz_gamma0.5 r27_60hz_gamma0.5 r27_15hz_gamma1 r27_60hz_gamma1 r27_15hz_gamma2 r27_60hz_gamma2
r27_15hz_gamma3 r27_60hz_gamma3 r27_30hz_gamma1.5 r27_30hz_gamma0.5 r27_30hz_gamma3
r27_30hz_gamma1.5_seed2 r27_30hz_gamma1.5_seed3 r20_30hz_gamma0.5 r20_30hz_gamma1 r20_30hz_gamma1.5
r20_30hz_gamma2 r20_30hz_gamma3 tall_30hz_gamma1 tall_30hz_gamma2 r22d4_40hz_gamma1.2
r22d4_40hz_gamma2.5""".split()
CAMPAIGN_DURATION = "3"
SCENE_BIN = {"tall": "r27-tall", "r22d4": "r22-d4"}


def _general():
    """The second campaign (``general/``): is the compaction law general?  Designed as an
    experiment, in order of value, each run (name, scene bin, seed, vibrate.py arguments):

    - materials: friction 15 / 35 deg, restitution 0.3 / 0.8, Young's modulus 5e7 Pa on the
      r20 bin (the base material, 25 deg / 0.5 / 1e7, is ``campaign/r20_*``), 30 Hz, Gamma 1, 2;
    - long holds of 20 s (600-1,200 cycles): r20 at 30 Hz Gamma 0.7, 1.5, 3; 60 Hz Gamma 1.5;
      friction 35 deg at 30 Hz Gamma 1.5;
    - frequency at fixed Gamma 1.5 (15, 45, 80 Hz; 30 and 60 Hz in ``campaign/``) and at a
      fixed amplitude of 0.414 mm (15, 20, 45 Hz: Gamma 0.37, 0.67, 3.37), r20;
    - Gamma 0.3 and 4 at 30 Hz, r20; seeds 2 and 3 of r20 at 30 Hz Gamma 1.5; seed 2 of r20 and of
      its E 5e7 Pa bed at Gamma 1 (the stiffer bed's small settlement: stiffness or packing?), and
      seed 2 at Gamma 0.3 (its one-time collapse: the packing's event or the drive's?), and seed 2
      of the E 1e8 Pa bed at Gamma 1 (it settles more than the E 5e7 Pa bed: packing or stiffness?);
    - bins: D/d 16 (r40: R 40 mm, fill about 65 mm) and a 0.3 m deep r20 bed, 30 Hz Gamma 1, 2;
    - the stiff and bouncy materials at 60 Hz Gamma 1.5, friction 15 deg held 20 s;
    - a third stiffness, E 1e8 Pa, at 30 Hz Gamma 1 and 2: with two stiff beds, leaving one
      out still leaves the other to tell the strain-amplitude term's eps_ref; and a stiff bed
      (E 5e7 Pa) in the r27 bin at 30 Hz Gamma 1, so that leaving the r20 bin out (or 30 Hz,
      with r20y5e7 at 60 Hz) still leaves a stiff bed in the fit; and that bed at 60 Hz Gamma 1, a
      stiff bed near lift-off outside the 25-30 Hz band (at Gamma 1.5 its landings strain it beyond
      eps_ref, so the 60 Hz Gamma 1.5 run cannot tell the term).
    """
    g3 = ["--duration", CAMPAIGN_DURATION]
    hold = ["--duration", "20", "--record-interval", "0.01"]
    runs = {"general-materials": [], "general-holds": [], "general-frequency": [], "general-gamma": [],
            "general-seeds": [], "general-bins": [], "general-more": [], "general-stiffness": [],
            "general-grain": [], "general-walls": [], "general-scatter": [], "general-lift": [],
            "general-transfer": [], "general-above": [], "general-depth": [], "general-longer": [], "general-packings": [],
            "general-groups": [], "general-groups2": []}
    for mat in ("f15", "f35", "e03", "e08", "y5e7"):
        for g in ("1", "2"):
            runs["general-materials"].append((f"r20{mat}_30hz_gamma{g}", f"r20-{mat}", "1",
                                              ["--frequency", "30", "--gamma", g] + g3))
    for b, f, g in (("r20", "30", "1.5"), ("r20", "30", "0.7"), ("r20", "60", "1.5"), ("r20", "30", "3"),
                    ("r20f35", "30", "1.5")):
        runs["general-holds"].append((f"{b}_{f}hz_gamma{g}_hold20s", b.replace("r20", "r20-").rstrip("-"), "1",
                                      ["--frequency", f, "--gamma", g] + hold))
    for f in ("15", "45", "80"):
        runs["general-frequency"].append((f"r20_{f}hz_gamma1.5", "r20", "1", ["--frequency", f, "--gamma", "1.5"] + g3))
    for f in ("15", "20", "45"):
        runs["general-frequency"].append((f"r20_{f}hz_a0.414mm", "r20", "1",
                                          ["--frequency", f, "--amplitude", "0.414e-3"] + g3))
    for g in ("0.3", "4"):
        runs["general-gamma"].append((f"r20_30hz_gamma{g}", "r20", "1", ["--frequency", "30", "--gamma", g] + g3))
    for s in ("2", "3"):
        runs["general-seeds"].append((f"r20_30hz_gamma1.5_seed{s}", "r20", s, ["--frequency", "30", "--gamma", "1.5"] + g3))
    # the stiffer bed at Gamma 1 settles a quarter of the base bed's: is it the stiffness or the packing?
    runs["general-seeds"].append(("r20_30hz_gamma1_seed2", "r20", "2", ["--frequency", "30", "--gamma", "1"] + g3))
    runs["general-seeds"].append(("r20y5e7_30hz_gamma1_seed2", "r20-y5e7", "2", ["--frequency", "30", "--gamma", "1"] + g3))
    # E 1e8 Pa at Gamma 1 settles more than E 5e7 Pa (3.96 against 1.42 mm): its packing, or the stiffness?
    runs["general-seeds"].append(("r20y1e8_30hz_gamma1_seed2", "r20-y1e8", "2", ["--frequency", "30", "--gamma", "1"] + g3))
    # Gamma 0.3 collapses 2.3 mm within 10 cycles, then nothing: an event of the packing or of the drive?
    runs["general-seeds"].append(("r20_30hz_gamma0.3_seed2", "r20", "2", ["--frequency", "30", "--gamma", "0.3"] + g3))
    for b in ("r40", "r20-deep"):
        for g in ("1", "2"):
            runs["general-bins"].append((f"{b.replace('-', '')}_30hz_gamma{g}", b, "1",
                                         ["--frequency", "30", "--gamma", g] + g3))
    for mat in ("y5e7", "e08"):
        runs["general-more"].append((f"r20{mat}_60hz_gamma1.5", f"r20-{mat}", "1",
                                     ["--frequency", "60", "--gamma", "1.5"] + g3))
    runs["general-more"].append(("r20f15_30hz_gamma1.5_hold20s", "r20-f15", "1",
                                 ["--frequency", "30", "--gamma", "1.5"] + hold))
    for g in ("1", "2"):
        runs["general-stiffness"].append((f"r20y1e8_30hz_gamma{g}", "r20-y1e8", "1",
                                          ["--frequency", "30", "--gamma", g] + g3))
    runs["general-stiffness"].append(("r27y5e7_30hz_gamma1", "r27-y5e7", "1", ["--frequency", "30", "--gamma", "1"] + g3))
    runs["general-stiffness"].append(("r20y5e7_60hz_gamma1", "r20-y5e7", "1", ["--frequency", "60", "--gamma", "1"] + g3))
    # a third grain size (6 mm, D/d 12) at two frequencies a factor 2 apart, below and above lift-off,
    # and held 20 s below it (the slow creep at Gamma 0.7); the stiff beds' third packings at Gamma 1
    for f, g in (("50", "0.7"), ("25", "0.7"), ("50", "1.5"), ("25", "1.5")):
        runs["general-grain"].append((f"r36d6_{f}hz_gamma{g}", "r36-d6", "1", ["--frequency", f, "--gamma", g] + g3))
    for mat in ("y1e8", "y5e7"):
        runs["general-grain"].append((f"r20{mat}_30hz_gamma1_seed3", f"r20-{mat}", "3",
                                      ["--frequency", "30", "--gamma", "1"] + g3))
    runs["general-grain"].append(("r36d6_25hz_gamma0.7_hold20s", "r36-d6", "1",
                                  ["--frequency", "25", "--gamma", "0.7"] + hold))
    # the deep bed, whose walls carry most of its weight: its second packing (the DEM's scatter
    # beside the twin's wall friction)
    for g in ("1", "2"):
        runs["general-walls"].append((f"r20deep_30hz_gamma{g}_seed2", "r20-deep", "2",
                                      ["--frequency", "30", "--gamma", g] + g3))
    # the stiff bed at 60 Hz, Gamma 1.5 settles 6.2 mm where its twin gives 8.6 (and the base bed's
    # twin follows it): the packing's scatter, or the twin's miss?
    for s in ("2", "3"):
        runs["general-scatter"].append((f"r20y5e7_60hz_gamma1.5_seed{s}", "r20-y5e7", s,
                                        ["--frequency", "60", "--gamma", "1.5"] + g3))
    # the stiff beds at 30 Hz, Gamma 1.5: is the 60 Hz bed's deficit at Gamma 1.5 the drive's Gamma
    # (the stiff bed's deficit fading as the bed lifts off) or its frequency?
    for mat, s in (("y5e7", "1"), ("y1e8", "1"), ("y5e7", "2")):
        runs["general-lift"].append((f"r20{mat}_30hz_gamma1.5" + (f"_seed{s}" if s != "1" else ""), f"r20-{mat}", s,
                                     ["--frequency", "30", "--gamma", "1.5"] + g3))
    # every material of the r20 bin at 30 Hz, again in the r36-d6 bin (6 mm grain, D/d 12) at 50 Hz: does
    # the material's effect fitted in one bin and band hold in another? (the folds that leave out r20 or
    # 25-30 Hz otherwise see one material only); the stiff grain also at Gamma 1, beside the base grain
    for mat in ("f15", "f35", "e03", "e08", "y5e7"):
        runs["general-transfer"].append((f"r36d6{mat}_50hz_gamma1.5", f"r36-d6-{mat}", "1",
                                         ["--frequency", "50", "--gamma", "1.5"] + g3))
    for b in ("r36-d6-y5e7", "r36-d6"):
        runs["general-transfer"].append((f"{b.replace('-', '')}_50hz_gamma1", b, "1", ["--frequency", "50", "--gamma", "1"] + g3))
    # above lift-off the twin settles alike at Gamma 1.5 and 4 where the DEM settles 10-20 % more at Gamma 2-3
    # than at 1.5: the step's shape (Gamma 1.25, 1.75, 2.5) and the DEM's own scatter up there (second packings)
    for g in ("1.25", "1.75", "2.5"):
        runs["general-above"].append((f"r20_30hz_gamma{g}", "r20", "1", ["--frequency", "30", "--gamma", g] + g3))
    for g in ("2", "3", "4"):
        runs["general-above"].append((f"r20_30hz_gamma{g}_seed2", "r20", "2", ["--frequency", "30", "--gamma", g] + g3))
    # the fill between the r20 bed (73 mm) and the deep one (0.30 m, which its twin overshoots by 93 % at Gamma 1
    # and 27 % at 2): how the walls' bracing grows with depth; and the deep bed between those two Gammas
    for g in ("1", "1.5", "2"):
        runs["general-depth"].append((f"r20mid_30hz_gamma{g}", "r20-mid", "1", ["--frequency", "30", "--gamma", g] + g3))
    runs["general-depth"].append(("r20deep_30hz_gamma1.5", "r20-deep", "1", ["--frequency", "30", "--gamma", "1.5"] + g3))
    # a hold five times the longest (100 s at 80 Hz: 8,000 cycles, where the 20 s holds reach 600-1,200): does
    # the kinetics' logarithmic creep hold an order of magnitude further in cycles?
    runs["general-longer"].append(("r20_80hz_gamma1.5_hold100s", "r20", "1",
                                   ["--frequency", "80", "--gamma", "1.5", "--duration", "100", "--record-interval", "0.01"]))
    # the stiff beds at Gamma 1, whose three packings each scatter by 37-38 % (standard deviation over mean):
    # a fourth and fifth packing of each, for their mean and their scatter
    for mat in ("y5e7", "y1e8"):
        for s in ("4", "5"):
            runs["general-packings"].append((f"r20{mat}_30hz_gamma1_seed{s}", f"r20-{mat}", s,
                                             ["--frequency", "30", "--gamma", "1"] + g3))
    # the DEM's own scatter beside every group's figure: a second packing in each group of the
    # cross-validation that had one packing only (the materials, the 15-20 and 40-45 Hz bands, the bins
    # r40, r36d6 and r20mid), each at a case the law misses most in its group or at Gamma 1
    for mat in ("f15", "f35", "e03", "e08"):
        runs["general-groups"].append((f"r20{mat}_30hz_gamma1_seed2", f"r20-{mat}", "2",
                                       ["--frequency", "30", "--gamma", "1"] + g3))
    for f in ("15", "45"):
        runs["general-groups"].append((f"r20_{f}hz_gamma1.5_seed2", "r20", "2", ["--frequency", f, "--gamma", "1.5"] + g3))
    runs["general-groups"].append(("r40_30hz_gamma2_seed2", "r40", "2", ["--frequency", "30", "--gamma", "2"] + g3))
    runs["general-groups"].append(("r36d6_25hz_gamma0.7_seed2", "r36-d6", "2", ["--frequency", "25", "--gamma", "0.7"] + g3))
    runs["general-groups"].append(("r20mid_30hz_gamma1_seed2", "r20-mid", "2", ["--frequency", "30", "--gamma", "1"] + g3))
    # the groups still with one packing each (the r22d4 bin, the tall bed, the long holds): a second packing
    # of each, at the group's largest miss (r22d4 at Gamma 2.5) or its first case, for the DEM's scatter
    # beside the group's figure; the long holds in the 6 mm bin (the cheapest) and at the r20 bin's Gamma 1.5
    runs["general-groups2"] = [
        ("r22d4_40hz_gamma2.5_seed2", "r22-d4", "2", ["--frequency", "40", "--gamma", "2.5"] + g3),
        ("r36d6_25hz_gamma0.7_hold20s_seed2", "r36-d6", "2", ["--frequency", "25", "--gamma", "0.7"] + hold),
        ("tall_30hz_gamma1_seed2", "r27-tall", "2", ["--frequency", "30", "--gamma", "1"] + g3),
        ("r20_30hz_gamma1.5_hold20s_seed2", "r20", "2", ["--frequency", "30", "--gamma", "1.5"] + hold)]
    return runs


def _controls():
    """Controls of the DEM's own protocol (``controls/``, not shaken cases of the compaction page), each
    run (name, scene bin, seed, vibrate.py arguments):

    - still beds: the stored protocol with no drive (Gamma 0, 1.5 s, then the usual rest): a deposit
      settled under local damping, shaken with none, may collapse by itself; how much, per bed;
    - relaxed shaking: the r20 bin's second packing rested 1 s without local damping (``--relax``) before
      30 Hz at Gamma 0.3, 1, 1.5, 3 for 3 s, beside the stored runs of that packing; and the relaxed bed
      held still (does the relaxation end the collapse?);
    - the stiff bed (E 5e7 Pa) at Gamma 1, whose five packings scatter most: each still, and each relaxed
      then shaken.
    """
    still = ["--frequency", "30", "--gamma", "0", "--duration", "1.5"]
    runs = [(f"{b.replace('-', '')}_still_seed{s}", b, s, still)
            for b, s in (("r20", "1"), ("r20", "2"), ("r20-y5e7", "1"), ("r20-e03", "2"), ("r20-e08", "2"),
                         ("r20-f15", "2"), ("r20-f35", "2"), ("r20-mid", "2"), ("r36-d6", "2"), ("r40", "2"),
                         ("r22-d4", "2"))]
    relax = ["--relax", "1", "--duration", "3", "--frequency", "30"]
    runs += [(f"r20_30hz_gamma{g}_relax1s_seed2", "r20", "2", relax + ["--gamma", g]) for g in ("0", "0.3", "1", "1.5", "3")]
    # the stiff bed at Gamma 1, whose five packings settle 1.4-3.0 mm: each packing still, and relaxed then
    # shaken (is the packings' scatter their own collapse?)
    runs += [(f"r20y5e7_still_seed{s}", "r20-y5e7", s, still) for s in ("2", "3", "4", "5")]
    runs += [(f"r20y5e7_30hz_gamma1_relax1s_seed{s}", "r20-y5e7", s, relax + ["--gamma", "1"])
             for s in ("1", "2", "3", "4", "5")]
    # every other packing of the stored runs held still, the most cases per CPU second first: the part of
    # each stored settlement that is its packing's own
    runs += [(f"{b.replace('-', '')}_still_seed{s}".replace("r27tall", "tall"), b, s, still) for b, s in (
        ("r27", "1"), ("r20-e08", "1"), ("r20-f15", "1"), ("r20-f35", "1"), ("r20-y1e8", "1"), ("r36-d6", "1"),
        ("r20-e03", "1"), ("r20-mid", "1"), ("r20", "3"), ("r20-y1e8", "2"), ("r20-y1e8", "3"), ("r20-y1e8", "4"),
        ("r20-y1e8", "5"), ("r22-d4", "1"), ("r36-d6-y5e7", "1"), ("r27", "2"), ("r27", "3"), ("r40", "1"),
        ("r20-deep", "1"), ("r20-deep", "2"), ("r27-y5e7", "1"), ("r36-d6-e03", "1"), ("r36-d6-e08", "1"),
        ("r36-d6-f15", "1"), ("r36-d6-f35", "1"), ("r27-tall", "1"))]
    return runs


def _above():
    """Soft beds driven above their fundamental (``above/``, not in the compaction law's fit), each run
    (name, scene bin, seed, vibrate.py arguments).

    Every bed of the fit rings far above its drive (the twins' drive over fundamental 0.03-0.43), while
    the measured wheat column (fundamental 3.5 Hz) was shaken at 23-48 Hz, 6.6-13.7 times its
    fundamental. The r20 bin with its grain's Young's modulus lowered to 1e5 and 2e4 Pa (the bed's
    fundamental about 10 and 4.5 times lower, f1 scaling as sqrt(E)) puts a DEM bed in that regime at
    30 and 60 Hz: does a bed driven above its fundamental compact only near the floor, as the law in
    its chain says, or throughout? Each packing also held still (its own collapse), a second packing of
    the softest bed, and a 20 s hold.
    """
    g3 = ["--duration", CAMPAIGN_DURATION]
    still = ["--frequency", "30", "--gamma", "0", "--duration", "1.5"]
    runs = [("r20y2e4_still_seed1", "r20-y2e4", "1", still), ("r20y1e5_still_seed1", "r20-y1e5", "1", still)]
    for mat, cases in (("y2e4", (("30", "1.5"), ("60", "1.5"), ("30", "0.7"), ("30", "3"), ("80", "1.5"))),
                       ("y1e5", (("30", "1.5"), ("60", "1.5"), ("30", "0.7")))):
        runs += [(f"r20{mat}_{f}hz_gamma{g}", f"r20-{mat}", "1", ["--frequency", f, "--gamma", g] + g3)
                 for f, g in cases]
    runs.append(("r20y2e4_30hz_gamma1.5_seed2", "r20-y2e4", "2", ["--frequency", "30", "--gamma", "1.5"] + g3))
    runs.append(("r20y2e4_still_seed2", "r20-y2e4", "2", still))
    runs.append(("r20y2e4_30hz_gamma1.5_hold20s", "r20-y2e4", "1",
                 ["--frequency", "30", "--gamma", "1.5", "--duration", "20", "--record-interval", "0.01"]))
    # the same grain in a bed twice as deep (its fundamental about half): driven up to about ten times it, the
    # wheat protocols' range of 6.6-13.7
    runs.append(("r20midy2e4_still_seed1", "r20-mid-y2e4", "1", still))
    runs += [(f"r20midy2e4_{f}hz_gamma1.5", "r20-mid-y2e4", "1", ["--frequency", f, "--gamma", "1.5"] + g3
              + (["--record-interval", "0.002"] if f == "100" else [])) for f in ("30", "60", "100")]
    # second packings, for the DEM's own scatter beside each figure: the softest grain's beds above twice
    # their fundamental, and the deeper bed near it
    runs += [(f"r20y2e4_{f}hz_gamma1.5_seed2", "r20-y2e4", "2", ["--frequency", f, "--gamma", "1.5"] + g3)
             for f in ("60", "80")]
    runs.append(("r20midy2e4_still_seed2", "r20-mid-y2e4", "2", still))
    runs += [(f"r20midy2e4_{f}hz_gamma1.5_seed2", "r20-mid-y2e4", "2", ["--frequency", f, "--gamma", "1.5"] + g3)
             for f in ("30", "60")]
    return runs


ABOVE = _above()
ABOVE_BY_NAME = {r[0]: r for r in ABOVE}
#: the soft beds' gravity-step tests (stiffness.py on their first packings): their own modulus and fundamental
ABOVE_STIFFNESS = {"r20y2e4_stiffness": "r20-y2e4", "r20y1e5_stiffness": "r20-y1e5",
                   "r20midy2e4_stiffness": "r20-mid-y2e4"}
CONTROLS = _controls()
CONTROLS_BY_NAME = {r[0]: r for r in CONTROLS}
GENERAL_SUBSETS = _general()
#: the order of value: a first pass of each group, then the rest
GENERAL = [r for k in ("general-materials", "general-holds", "general-frequency", "general-gamma",
                       "general-seeds", "general-bins", "general-more", "general-stiffness",
                       "general-grain", "general-walls", "general-scatter", "general-lift", "general-transfer",
                       "general-above", "general-depth", "general-longer",
                       "general-packings", "general-groups", "general-groups2")
           for r in GENERAL_SUBSETS[k]]
GENERAL_BY_NAME = {r[0]: r for r in GENERAL}


class Selection(Exception):
    pass


def parse(name):
    """A campaign run name BIN_{F}hz_gamma{G}[_seed{S}] -> (bin, frequency, gamma, seed)."""
    try:
        b, tail = name.split("_", 1)
        f, rest = tail.split("hz_gamma", 1)
        g, _, seed = rest.partition("_seed")
    except ValueError:
        raise Selection(f"not a campaign run name: {name}") from None
    if b not in ("r27", "r20", "tall", "r22d4"):
        raise Selection(f"unknown bin in {name}")
    return b, f, g, seed or "1"


class Plan:
    """The deposits and runs of the selected runs, with their commands."""

    def __init__(self, data, work, runner, pin=(), force=False):
        self.data, self.work, self.runner, self.pin, self.force = data, work, runner, list(pin), force
        self.camp = os.path.join(data, "campaign")
        self.deposits = {}   # (scene bin, seed) -> dict(pack, rest, argv, outputs)
        self.runs = []       # dicts: name, output, argv, outputs, needs

    @staticmethod
    def scene(scene_bin):
        return os.path.join(SCENES, f"wheat-bin-{scene_bin}.toml")

    def command(self, script, *args):
        return self.pin + ["nice", "-n", "10"] + self.runner + [os.path.join("yade_scripts", script), *args]

    def packing(self, scene_bin, seed, rest):
        key = (scene_bin, seed)
        pack = os.path.join(self.work, f"{scene_bin}_seed{seed}.yade.gz")
        if key in self.deposits:
            return pack
        if os.path.exists(pack) and os.path.exists(rest) and not self.force:
            return pack
        hist = rest if not (os.path.exists(rest) and not self.force) else os.path.join(
            self.work, f"{scene_bin}_seed{seed}_rest.h5")
        tmp_pack = os.path.join(self.work, f"part_{scene_bin}_seed{seed}.yade.gz")
        tmp_hist = os.path.join(self.work, f"part_{scene_bin}_seed{seed}_rest.h5")
        extra = ["--set", f"dem.seed={seed}"] if seed != "1" else []
        self.deposits[key] = {"name": f"{scene_bin}_seed{seed}_deposit", "output": hist,
                              "argv": self.command("deposit.py", "--scene", self.scene(scene_bin), *extra,
                                                   "--out", tmp_pack, "--history", tmp_hist),
                              "outputs": [(tmp_pack, pack), (tmp_hist, hist)]}
        return pack

    def add(self, name, output, script, pack, scene_bin, args):
        if os.path.exists(output) and not self.force:
            return
        tmp = os.path.join(self.work, f"part_{name}.h5")
        self.runs.append({"name": name, "output": output, "outputs": [(tmp, output)],
                          "argv": self.command(script, pack, "--scene", self.scene(scene_bin), *args,
                                               "--history", tmp)})

    def campaign_run(self, name):
        b, f, g, seed = parse(name)
        scene_bin = SCENE_BIN.get(b, b)
        if seed == "1" and b in ("r27", "r20"):
            rest = os.path.join(self.work, f"{scene_bin}_seed1_rest.h5")
        elif b in SCENE_BIN:
            rest = os.path.join(self.camp, f"{b}_rest.h5")
        else:
            rest = os.path.join(self.camp, f"{b}_seed{seed}_rest.h5")
        output = os.path.join(self.camp, f"{name}.h5")
        if os.path.exists(output) and not self.force:
            return
        pack = self.packing(scene_bin, seed, rest)
        self.add(name, output, "vibrate.py", pack, scene_bin,
                 ["--frequency", f, "--gamma", g, "--duration", CAMPAIGN_DURATION])

    def stored_rest(self, scene_bin, seed):
        """The history of a packing's deposit: where its campaign keeps it (the first runs' ``{bin}_rest.h5``,
        the campaign's ``campaign/``), else ``general/{bin}_seed{S}_rest.h5`` (where a new one goes)."""
        short = {v: k for k, v in SCENE_BIN.items()}.get(scene_bin, scene_bin)
        stored = [os.path.join(self.data, f"{scene_bin}_rest.h5")] if seed == "1" else []
        stored += [os.path.join(self.camp, f"{short}_rest.h5")] if seed == "1" and short in SCENE_BIN else []
        stored += [os.path.join(self.camp, f"{scene_bin}_seed{seed}_rest.h5"),
                   os.path.join(self.data, "general", f"{scene_bin}_seed{seed}_rest.h5")]
        return next((r for r in stored if os.path.exists(r)), stored[-1])

    def _run_in(self, folder, spec, rest=None):
        """A run ``spec`` (name, scene bin, seed, vibrate.py arguments) into ``folder`` of the data, from its
        packing (its deposit's history ``rest``, by default where :meth:`stored_rest` finds it)."""
        name, scene_bin, seed, args = spec
        output = os.path.join(self.data, folder, f"{name}.h5")
        if os.path.exists(output) and not self.force:
            return
        os.makedirs(os.path.dirname(output), exist_ok=True)
        pack = self.packing(scene_bin, seed, rest or self.stored_rest(scene_bin, seed))
        self.add(name, output, "vibrate.py", pack, scene_bin, args)

    def general_run(self, name):
        self._run_in("general", GENERAL_BY_NAME[name])

    def control_run(self, name):
        self._run_in("controls", CONTROLS_BY_NAME[name])

    def above_run(self, name):
        """A soft bed's run: its deposit's history is kept beside its runs, in ``above/``."""
        _, scene_bin, seed, _ = spec = ABOVE_BY_NAME[name]
        self._run_in("above", spec, os.path.join(self.data, "above", f"{scene_bin}_seed{seed}_rest.h5"))

    def above_stiffness(self, name):
        scene_bin = ABOVE_STIFFNESS[name]
        output = os.path.join(self.data, "above", f"{name}.h5")
        rest = os.path.join(self.data, "above", f"{scene_bin}_seed1_rest.h5")
        self.add(name, output, "stiffness.py", self.packing(scene_bin, "1", rest), scene_bin, [])

    def missing(self, *outputs):
        return self.force or not all(os.path.exists(o) for o in outputs)

    def stored(self, prefix):
        for b in ("r27", "r20"):
            if not b.startswith(prefix) or not self.missing(
                    *(os.path.join(self.data, f"{b}_30hz_gamma{g}.h5") for g in FIRST_GAMMAS)):
                continue
            pack = self.packing(b, "1", os.path.join(self.data, f"{b}_rest.h5"))
            for g in FIRST_GAMMAS:
                self.add(f"{b}_30hz_gamma{g}", os.path.join(self.data, f"{b}_30hz_gamma{g}.h5"), "vibrate.py", pack,
                         b, ["--gamma", g])

    def stiffness(self, prefix):
        for b in ("r27", "r20"):
            if not b.startswith(prefix) or not self.missing(os.path.join(self.data, "stiffness", f"{b}_stiffness.h5")):
                continue
            pack = self.packing(b, "1", os.path.join(self.data, f"{b}_rest.h5"))
            self.add(f"{b}_stiffness", os.path.join(self.data, "stiffness", f"{b}_stiffness.h5"), "stiffness.py",
                     pack, b, [])

    def select(self, sel):
        if sel == "campaign":
            for r in CAMPAIGN:
                self.campaign_run(r)
        elif sel == "general":
            for r in GENERAL:
                self.general_run(r[0])
        elif sel == "controls":
            for r in CONTROLS:
                self.control_run(r[0])
        elif sel in CONTROLS_BY_NAME:
            self.control_run(sel)
        elif sel == "above":
            for r in ABOVE:
                self.above_run(r[0])
            for name in ABOVE_STIFFNESS:
                self.above_stiffness(name)
        elif sel in ABOVE_STIFFNESS:
            self.above_stiffness(sel)
        elif sel in ABOVE_BY_NAME:
            self.above_run(sel)
        elif sel in GENERAL_SUBSETS:
            for r in GENERAL_SUBSETS[sel]:
                self.general_run(r[0])
        elif sel in GENERAL_BY_NAME:
            self.general_run(sel)
        elif sel in SUBSETS:
            for r in SUBSETS[sel]:
                self.campaign_run(r)
        elif "hz_gamma" in sel:
            self.campaign_run(sel)
        elif sel == "stiffness" or sel.startswith("stiffness-"):
            self.stiffness(sel[len("stiffness-"):] if "-" in sel else "")
        elif sel == "" or "r27".startswith(sel) or "r20".startswith(sel):
            self.stored(sel)
        else:
            raise Selection(f"unknown selector {sel} (a bin prefix, campaign, {', '.join(SUBSETS)}, stiffness, or a "
                            "run name)")


def yade_env():
    """The environment YADE runs in: Debian's Python must not see the project's venv (one thread)."""
    from sim.api import system_python_env

    return system_python_env(OMP_NUM_THREADS="1")


def stop_reached(stop_at):
    return stop_at is not None and datetime.datetime.now() >= stop_at


def run_phase(tasks, executor, work, stop_at, label):
    """Submit one phase's tasks; return the names that failed."""
    from sim.api import run_commands

    if not tasks:
        return []
    if stop_reached(stop_at):
        print(f"== {label}: not started ({len(tasks)} tasks; YADE_STOP_AT passed)", file=sys.stderr)
        return []
    env = yade_env()
    items = []
    for i, t in enumerate(tasks):
        items.append(((i,), ([{"index": i, "argv": t["argv"], "cwd": ROOT, "env": env, "outputs": t["outputs"],
                               "log": os.path.join(work, f"{t['name']}.log")}],)))
        print(f"== {t['name']}: submitted {datetime.datetime.now():%F %T}", file=sys.stderr)
    failed = []

    def done(row):
        t = tasks[row["index"]]
        if row["status"] == "complete":
            print(f"== {t['name']}: {t['output']} written, {row['wall_time']:.0f} s wall", file=sys.stderr)
            with open(os.path.join(work, "wall_times.tsv"), "a") as fh:
                fh.write(f"{datetime.datetime.now():%F %T}\t{t['name']}\t{t['output']}\t{row['wall_time']:.0f}\n")
        else:
            print(f"== {t['name']}: FAILED ({row['error']}), nothing written", file=sys.stderr)
            failed.append(t["name"])

    executor.run(run_commands, items, lambda i: None, done)
    return failed


def main(argv=None):
    try:
        from sim.api import EXECUTORS, SimError, make_executor
    except ModuleNotFoundError:
        print("make_yade_runs.py: the sim package is not importable: run it from the project's environment "
              "(. .venv/bin/activate)", file=sys.stderr)
        return 2

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("selectors", nargs="*", help="what to run (default: the first stored runs of both bins)")
    ap.add_argument("--list", action="store_true", help="print the selected runs and their state; run nothing")
    ap.add_argument("--executor", choices=EXECUTORS, default="serial")
    ap.add_argument("--workers", type=int)
    ap.add_argument("--scheduler", metavar="ADDR")
    ap.add_argument("--force", action="store_true", help="redo runs whose output exists (also FORCE=1)")
    ap.add_argument("--data", default=DATA, help=argparse.SUPPRESS)  # tests: another output folder
    args = ap.parse_args(argv)
    work = os.environ.get("YADE_WORK") or os.path.join(tempfile.gettempdir(), "yade-campaign")
    runner = shlex.split(os.environ.get("YADE_RUNNER", "/usr/bin/python3"))
    pin = ["taskset", "-c", os.environ["YADE_CPUS"]] if os.environ.get("YADE_CPUS") else []
    stop = os.environ.get("YADE_STOP_AT")
    stop_at = datetime.datetime.fromisoformat(stop) if stop else None
    force = args.force or bool(os.environ.get("FORCE"))
    plan = Plan(os.path.abspath(args.data), work, runner, pin, force)
    selectors = args.selectors or [""]
    try:
        for sel in selectors:
            plan.select(sel)
    except Selection as exc:
        print(f"make_yade_runs.py: {exc}", file=sys.stderr)
        return 2
    if args.list:
        listed = Plan(plan.data, work, runner, pin, force=True)
        for sel in selectors:
            listed.select(sel)
        for r in listed.runs:
            print(("done  " if os.path.exists(r["output"]) else "to do ") + r["name"])
        return 0
    os.makedirs(work, exist_ok=True)
    import fcntl

    lock = open(os.path.join(work, "lock"), "w")  # one instance at a time: the runs share YADE_WORK
    try:
        fcntl.flock(lock, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except OSError:
        print(f"make_yade_runs.py: another instance is running (lock {lock.name})", file=sys.stderr)
        return 1
    os.makedirs(plan.camp, exist_ok=True)
    os.makedirs(os.path.join(plan.data, "general"), exist_ok=True)
    os.makedirs(os.path.join(plan.data, "stiffness"), exist_ok=True)
    try:
        executor = make_executor(args.executor, args.workers, args.scheduler)
    except SimError as exc:
        print(f"make_yade_runs.py: {exc}", file=sys.stderr)
        return 2
    try:
        failed = run_phase(list(plan.deposits.values()), executor, work, stop_at, "deposits")
        if failed:
            print(f"== failed: {' '.join(failed)}; the runs from them are not started", file=sys.stderr)
            return 1
        failed = run_phase(plan.runs, executor, work, stop_at, "runs")
    finally:
        executor.close()
    if failed:
        print(f"== failed: {' '.join(failed)}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
