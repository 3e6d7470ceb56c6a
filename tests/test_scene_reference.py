"""`sim scenes --show` and the generated key reference (docs/keys.md)."""

import json
import tomllib
from pathlib import Path

import numpy as np
import pytest

from sim.cli.main import main
from sim.model.chain import build_chain
from sim.scene import load_scene, named_scenes
from sim.scene.load import _read_source, scene_from_text
from sim.scene.schema import ALL_KEYS

DOC = Path(__file__).resolve().parents[1] / "docs" / "keys.md"
NAMES = sorted(named_scenes())


def _show(capsys, *args):
    code = main(["scenes", *args])
    out = capsys.readouterr()
    return code, out.out, out.err


@pytest.mark.parametrize("name", NAMES)
def test_show_prints_the_shipped_file(name, capsys, tmp_path):
    code, out, err = _show(capsys, "--show", name)
    assert code == 0 and err == ""
    assert out == _read_source(name)[0]
    tomllib.loads(out)
    copy = tmp_path / "my.toml"
    copy.write_text(out)
    assert load_scene(str(copy)).data == load_scene(name).data


@pytest.mark.parametrize("name", NAMES)
def test_show_resolved_is_the_scene_with_defaults(name, capsys):
    code, out, _ = _show(capsys, "--show", name, "--resolved")
    scene = load_scene(name)
    assert code == 0 and out == scene.to_toml()
    assert scene_from_text(out, "shown").data == scene.data


def test_show_json(capsys):
    code, out, err = _show(capsys, "--show", "three-dof", "--json")
    assert code == 0 and err == ""
    doc = json.loads(out)
    assert doc == {"name": "three-dof", "toml": _read_source("three-dof")[0]}


def test_list_json_is_name_to_description(capsys):
    code, out, _ = _show(capsys, "--json")
    assert code == 0 and json.loads(out) == named_scenes()


@pytest.mark.parametrize("args", [["--show", "wheat-model-bim"], ["--show", "wheat-model-bim", "--json"],
                                  ["--show", "wheat-model-bim", "--resolved"]])
def test_show_unknown_name_exit_2_one_line_with_the_nearest(args, capsys):
    code, out, err = _show(capsys, *args)
    lines = err.strip().splitlines()
    assert code == 2 and out == ""
    assert len(lines) == 1 and lines[0].startswith("sim scenes: error:")
    assert "did you mean `wheat-model-bin`?" in lines[0]


def test_resolved_needs_show(capsys):
    code, out, err = _show(capsys, "--resolved")
    assert code == 2 and out == ""
    assert err.strip() == "sim scenes: error: --resolved needs --show NAME"


# ----------------------------------------------------------------------------- key reference
def _reference():
    from sim.scene.reference import key_reference_markdown

    return key_reference_markdown()


def _rows(text):
    """dotted key -> the cells of its table row."""
    rows = {}
    for line in text.splitlines():
        if line.startswith("| `"):
            cells = [c.strip() for c in line.strip("|").split(" | ")]
            rows[cells[0].strip("`")] = cells
    return rows


@pytest.mark.parametrize("dotted", sorted(ALL_KEYS))
def test_every_key_has_a_doc(dotted):
    spec = ALL_KEYS[dotted]
    assert spec.doc.strip(), f"give `{dotted}` a doc string in sim/scene/schema.py"
    if spec.required is not None:
        assert spec.needs.strip(), f"`{dotted}` is required by a predicate: say when in Key(needs=...)"


@pytest.mark.parametrize("dotted", sorted(ALL_KEYS))
def test_reference_row_has_unit_default_and_doc(dotted):
    spec = ALL_KEYS[dotted]
    row = _rows(_reference())[dotted]
    header = ["key", "kind", "unit", "default", "allowed", "needed when", "meaning"]
    assert len(row) == len(header)
    cell = dict(zip(header, row))
    assert cell["kind"] == spec.kind
    assert cell["unit"] == (spec.unit or "-")
    if spec.default is not None:
        default = list(spec.default) if isinstance(spec.default, tuple) else spec.default
        assert tomllib.loads(f"v = {cell['default'].strip('`')}")["v"] == default
    assert spec.doc.split(";")[0].replace("|", "\\|") in cell["meaning"]


def test_reference_has_every_key_once():
    rows = [line for line in _reference().splitlines() if line.startswith("| `")]
    assert sorted(_rows(_reference())) == sorted(ALL_KEYS) and len(rows) == len(ALL_KEYS)


def test_committed_doc_is_up_to_date():
    assert DOC.is_file(), "docs/keys.md is missing: python3 -m sim.scene.reference --write"
    assert DOC.read_text() == _reference(), (
        "docs/keys.md differs from the schema: regenerate it with `python3 -m sim.scene.reference --write`")


def test_write_regenerates(tmp_path, capsys):
    from sim.scene.reference import main as ref_main

    out = tmp_path / "keys.md"
    assert ref_main(["--write", str(out)]) == 0
    assert out.read_text() == _reference()
    assert ref_main([]) == 0
    assert capsys.readouterr().out == _reference()


# ----------------------------------------------------------------------------- the notes' claims
def test_bin_diameter_does_not_enter_the_chain():
    """docs/keys.md: the per-unit-area chain is the same for any bin diameter."""
    narrow = build_chain(load_scene("wheat-model-bin-thesis", ["bin.diameter=0.05"]))
    wide = build_chain(load_scene("wheat-model-bin-thesis", ["bin.diameter=4.0"]))
    for name in ("mass", "stiffness", "stiffness_max", "preload", "weight", "thickness", "overburden"):
        assert np.array_equal(getattr(narrow, name), getattr(wide, name)), name


def test_layer_count_is_physical():
    """docs/keys.md: k_A is per kernel contact, so f1 ~ 1/sqrt(layers.count) (not a mesh refinement)."""
    from sim.modes import natural_modes

    def f1(count):
        ch = build_chain(load_scene("wheat-model-bin-thesis", [f"layers.count={count}"]))
        return float(np.sqrt(natural_modes(ch.mass, ch.stiffness, count=1, vectors=False).omega2[0]))

    assert f1(60) / f1(240) == pytest.approx(2.0, rel=1e-2)
