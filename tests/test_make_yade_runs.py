"""validation/make_yade_runs.py: the DEM campaign as tasks on sim sweep's executors.

YADE itself takes minutes per run, so a stand-in program takes its place
(``YADE_RUNNER``): it writes the files the real scripts write and logs its arguments.
Checked: the deposit a run needs goes first, once; each run writes its output only when
it ends well (a failing one leaves nothing); existing outputs are skipped on a rerun; the
local pool runs them as the serial executor does.
"""

import json
import os
import sys

import pytest

from conftest import validation_script

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))

FAKE = r'''
import json, os, sys
script, args = os.path.basename(sys.argv[1]), sys.argv[2:]
with open(os.environ["FAKE_LOG"], "a") as fh:
    fh.write(json.dumps([script] + args) + "\n")
def arg(flag):
    return args[args.index(flag) + 1]
if "--gamma" in args and arg("--gamma") == os.environ.get("FAKE_FAIL_GAMMA"):
    open(arg("--history"), "w").write("partial")
    sys.exit(1)
for flag in ("--out", "--history"):
    if flag in args:
        open(arg(flag), "w").write(script)
'''


@pytest.fixture()
def mod():
    return validation_script("make_yade_runs")


@pytest.fixture()
def fake(tmp_path, monkeypatch):
    prog = tmp_path / "fake_yade.py"
    prog.write_text(FAKE)
    log = tmp_path / "calls.log"
    monkeypatch.setenv("YADE_RUNNER", f"{sys.executable} {prog}")
    monkeypatch.setenv("YADE_WORK", str(tmp_path / "work"))
    monkeypatch.setenv("FAKE_LOG", str(log))
    monkeypatch.delenv("FORCE", raising=False)

    def calls():
        return [json.loads(line) for line in log.read_text().splitlines()] if log.exists() else []
    return calls


@pytest.mark.parametrize("executor", ["serial", "local"])
def test_deposit_first_then_runs_each_output_once(mod, fake, tmp_path, executor):
    data = tmp_path / "data"
    assert mod.main(["campaign-check", "--executor", executor, "--workers", "2", "--data", str(data)]) == 0
    calls = fake()
    assert [c[0] for c in calls] == ["deposit.py", "vibrate.py", "vibrate.py"]
    assert "--scene" in calls[0] and calls[0][calls[0].index("--scene") + 1].endswith("wheat-bin-r22-d4.toml")
    gammas = sorted(c[c.index("--gamma") + 1] for c in calls[1:])
    assert gammas == ["1.2", "2.5"] and all(c[c.index("--frequency") + 1] == "40" for c in calls[1:])
    for g in ("1.2", "2.5"):
        assert (data / "campaign" / f"r22d4_40hz_gamma{g}.h5").read_text() == "vibrate.py"
    assert (data / "campaign" / "r22d4_rest.h5").read_text() == "deposit.py"
    # a rerun finds every output and runs nothing
    assert mod.main(["campaign-check", "--executor", executor, "--data", str(data)]) == 0
    assert len(fake()) == 3


def test_a_failing_run_leaves_no_output(mod, fake, tmp_path, monkeypatch):
    monkeypatch.setenv("FAKE_FAIL_GAMMA", "2.5")
    data = tmp_path / "data"
    assert mod.main(["campaign-check", "--executor", "local", "--workers", "2", "--data", str(data)]) == 1
    assert (data / "campaign" / "r22d4_40hz_gamma1.2.h5").exists()
    assert not (data / "campaign" / "r22d4_40hz_gamma2.5.h5").exists()


def test_unknown_selector_exits_2(mod, fake, tmp_path, capsys):
    assert mod.main(["campaign-nope", "--data", str(tmp_path)]) == 2
    assert "unknown selector campaign-nope" in capsys.readouterr().err


def test_the_shipped_list_matches_the_stored_campaign(mod, capsys):
    """Every campaign run the script knows is a stored file (the campaign is complete)."""
    assert mod.main(["--list", "campaign"]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert len(lines) == len(mod.CAMPAIGN) and all(line.startswith("done  ") for line in lines)


def test_controls_are_stored_apart_from_the_shaken_cases(mod, fake, tmp_path):
    """A control (a still bed, a relaxed run) goes to ``controls/``, where the compaction page does not
    look for cases; a relaxed run passes ``--relax`` to vibrate.py after the deposit of its packing."""
    data = tmp_path / "data"
    assert mod.main(["r20_30hz_gamma1_relax1s_seed2", "r20_still_seed2", "--data", str(data)]) == 0
    calls = fake()
    assert [c[0] for c in calls] == ["deposit.py", "vibrate.py", "vibrate.py"]
    assert calls[0][calls[0].index("--set") + 1] == "dem.seed=2"
    relaxed = next(c for c in calls[1:] if "--relax" in c)
    assert relaxed[relaxed.index("--relax") + 1] == "1" and relaxed[relaxed.index("--gamma") + 1] == "1"
    still = next(c for c in calls[1:] if "--relax" not in c)
    assert still[still.index("--gamma") + 1] == "0"
    assert sorted(p.name for p in (data / "controls").iterdir()) == ["r20_30hz_gamma1_relax1s_seed2.h5",
                                                                     "r20_still_seed2.h5"]
    assert not (data / "general").exists() or not any((data / "general").glob("*relax*"))
