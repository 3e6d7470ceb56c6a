"""Damaged histories written by ``sim run``: ``sim info`` and ``sim compare`` exit 2 with one line.

A history overwritten or cut by a second writer while the first was writing must not
give a traceback, and ``sim compare`` must not answer 1 ("differs") about it: 1 tells
a script that two good files differ. Every damaged variant either reads consistently
(the damage hit bytes that nothing reads) or gives exit 2 and one line on stderr.
"""

import json

import pytest

from sim.cli.main import main
from test_history_reader import break_root_group, damaged_copy, offsets

#: how one command may end on a damaged file: read it (0) or refuse it in one line (2)
CODES = (0, 2)


@pytest.fixture(scope="module")
def real_history(tmp_path_factory):
    """A short real run of the default scene (complete, with a checkpoint)."""
    path = tmp_path_factory.mktemp("real") / "s.h5"
    assert main(["run", "wheat-model-bin-thesis", "--set", "run.duration=0.2", "-o", str(path), "--quiet"]) == 0
    return path


def commands(damaged, good):
    """The commands of the report, as argv lists, each with its name.

    compare takes ``--overlap --resample``: what is judged here is whether the damaged
    file reads consistently, so it is compared on the records both files hold (a second
    writer's shorter run over the first one's bytes reads as that shorter run).
    """
    return {
        "info": ["info", damaged],
        "info --json": ["info", damaged, "--json"],
        "compare dam good": ["compare", damaged, good, "--overlap", "--resample"],
        "compare good dam": ["compare", good, damaged, "--overlap", "--resample"],
    }


def outcomes(capsys, damaged, good):
    """name -> (exit code, stdout, stderr) of every command on one damaged file."""
    found = {}
    for name, argv in commands(damaged, good).items():
        code = main([str(a) for a in argv])
        out, err = capsys.readouterr()
        found[name] = (code, out, err)
    return found


def problems(found, damaged):
    """What is wrong with the outcomes of one damaged file (empty if nothing)."""
    wrong = []
    for name, (code, out, err) in found.items():
        command = name.split()[0]
        if code not in CODES:
            wrong.append(f"{name}: exit {code}: {err.strip().splitlines()[-1:] or out[-200:]}")
        elif code == 2 and not (err.startswith(f"sim {command}: error: {damaged}: ") and err.count("\n") == 1):
            wrong.append(f"{name}: exit 2 but stderr is {err[:300]!r}")
        elif code == 0 and err:
            wrong.append(f"{name}: exit 0 with stderr {err[:300]!r}")
    info_codes = {found["info"][0], found["info --json"][0]}
    if len(info_codes) != 1:
        wrong.append(f"info and info --json disagree: {info_codes}")
    compare_codes = {found["compare dam good"][0], found["compare good dam"][0]}
    if len(compare_codes) != 1:
        wrong.append(f"compare disagrees with itself across the two orders: {compare_codes}")
    if found["info --json"][0] == 0:
        json.loads(found["info --json"][1])
    return wrong


@pytest.mark.parametrize("fill", ["zero", "random"])
def test_damage_at_every_offset_exits_0_or_2_with_one_line(capsys, tmp_path, real_history, fill):
    damaged = tmp_path / "dam.h5"
    report, refused = {}, 0
    for offset in offsets(real_history):
        found = outcomes(capsys, damaged_copy(real_history, damaged, offset, fill), real_history)
        refused += found["info"][0] == 2
        wrong = problems(found, damaged)
        if wrong:
            report[offset] = wrong
    assert report == {}
    assert refused > 0  # some offsets did hit the B-trees and heaps


def test_the_reported_case_wrong_b_tree_signature(capsys, tmp_path, real_history):
    """``sim info s.h5`` gave a traceback ``wrong B-tree signature`` and exit 1."""
    damaged = break_root_group(real_history, tmp_path / "dam.h5")
    found = outcomes(capsys, damaged, real_history)
    assert problems(found, damaged) == []
    assert {code for code, _, _ in found.values()} == {2}
    assert "damaged or truncated history" in found["info"][2] and "wrong B-tree signature" in found["info"][2]


def test_truncated_to_half(capsys, tmp_path, real_history):
    damaged = tmp_path / "half.h5"
    data = real_history.read_bytes()
    damaged.write_bytes(data[: len(data) // 2])
    found = outcomes(capsys, damaged, real_history)
    assert problems(found, damaged) == []
    assert {code for code, _, _ in found.values()} == {2}
    assert "damaged or truncated history" in found["info"][2]


def test_second_writer_over_a_running_first(capsys, tmp_path, real_history):
    """A new history started at the same path over the first run's bytes."""
    fresh = tmp_path / "fresh.h5"
    assert main(["run", "wheat-model-bin-thesis", "--set", "run.duration=0.01", "-o", str(fresh), "--quiet"]) == 0
    data = bytearray(real_history.read_bytes())
    head = fresh.read_bytes()
    data[: len(head)] = head
    damaged = tmp_path / "both.h5"
    damaged.write_bytes(bytes(data))
    found = outcomes(capsys, damaged, real_history)
    assert problems(found, damaged) == []


def test_resume_of_a_damaged_history_exits_2(capsys, tmp_path, real_history):
    """``sim run --resume`` reads the stored scene through the reader: damage gives one line, exit 2."""
    damaged = break_root_group(real_history, tmp_path / "dam.h5")
    code = main(["run", "--resume", str(damaged), "--quiet"])
    _, err = capsys.readouterr()
    assert code == 2 and err.count("\n") == 1 and "damaged or truncated history" in err
