"""Reading a history never changes it: ``sim info``, ``plot``, ``export``, ``compare``, ``pressure``.

Each command runs on a history made read-only (mode 0444); its bytes (md5) are the same
after, and every HDF5 open of it is in mode "r" (the tests may run as root, for whom
0444 does not stop a write).
"""

import hashlib
import os

import pytest

from conftest import make_history
from sim.cli.main import main


@pytest.fixture(scope="module")
def history(tmp_path_factory):
    """A short two-step protocol recording the consolidation (a /protocol, per-layer records), read-only."""
    path = make_history(tmp_path_factory.mktemp("ro") / "run.h5", "wheat-protocol-30hz",
                        "excitation.amplitudes=[1e-4, 2e-4]", "excitation.hold=0.1", "run.duration=0.4",
                        'run.record=["consolidation"]')
    path.chmod(0o444)
    return path


COMMANDS = {
    "info": ["info", "{h}"],
    "info --json": ["info", "{h}", "--json"],
    "plot": ["plot", "{h}", "-o", "{tmp}/fig.png"],
    "plot layers": ["plot", "{h}", "consolidation", "protocol", "-o", "{tmp}/fig.png"],
    "export": ["export", "{h}", "--csv", "{tmp}/csv"],
    "compare": ["compare", "{h}", "{h}"],
    "pressure": ["pressure", "{h}", "--json"],
    "pressure -o": ["pressure", "{h}", "-o", "{tmp}/p.h5"],
}


@pytest.mark.parametrize("command", COMMANDS)
def test_reading_never_changes_the_history(capsys, tmp_path, history, h5_modes, command):
    before = hashlib.md5(history.read_bytes()).hexdigest()
    argv = [a.format(h=history, tmp=tmp_path) for a in COMMANDS[command]]
    assert main(argv) == 0, capsys.readouterr().err
    assert hashlib.md5(history.read_bytes()).hexdigest() == before
    assert set(h5_modes.get(os.path.realpath(history), ["r"])) == {"r"}
