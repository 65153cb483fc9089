"""crirl.formats reads like the C++ readers: every file of bad_files.BAD is
refused by `crirl convert` and by formats.read with the same message (a
crirl.FormatError, a ValueError), and every file of bad_files.GOOD is read
to the same content."""
import numpy as np
import pytest

from crirl import FormatError, formats
from bad_files import BAD, GOOD


def cli_flags(flags):
    return [str(f) for f in flags]


@pytest.mark.parametrize("name, filename, write, flags, kwargs", BAD, ids=[b[0] for b in BAD])
def test_bad_file_same_refusal_as_the_cli(tmp_path, cli, name, filename, write, flags, kwargs):
    path = tmp_path / filename
    write(str(path))
    p = cli("convert", path, tmp_path / "out.csv", *cli_flags(flags), check=False)
    assert p.returncode != 0, f"crirl convert accepted {name}"
    lines = [l for l in p.stderr.splitlines() if l.startswith("crirl: error: ")]
    assert lines, p.stderr
    cli_message = lines[0][len("crirl: error: "):]
    with pytest.raises(FormatError) as e:
        formats.read(str(path), **kwargs)
    assert isinstance(e.value, ValueError)
    assert str(e.value) == cli_message


@pytest.mark.parametrize("name, filename, write, flags, kwargs", GOOD, ids=[g[0] for g in GOOD])
def test_good_file_same_content_as_the_cli(tmp_path, cli, name, filename, write, flags, kwargs):
    path = tmp_path / filename
    write(str(path))
    cli("convert", path, tmp_path / "out.csv", *cli_flags(flags))
    mine = formats.read(str(path), **kwargs)
    theirs = formats.read(str(tmp_path / "out.csv"))
    assert mine.finite == theirs.finite and len(mine.states) == len(theirs.states)
    for a, b in zip(mine.states + mine.actions, theirs.states + theirs.actions):
        np.testing.assert_array_equal(a, b)
    assert mine.terminated == theirs.terminated
    assert (mine.rewards is None) == (theirs.rewards is None)
    if mine.rewards is not None:
        for a, b in zip(mine.rewards, theirs.rewards):
            np.testing.assert_array_equal(a, b)


def test_read_features_refuses_like_the_cli(tmp_path, cli, taxi):
    bad = tmp_path / "f.csv"
    bad.write_text("state,f0\n0,1\n2,nan\n")
    p = cli("solve", "--trajectories", taxi / "trajectories.csv", "--features", bad, check=False)
    with pytest.raises(FormatError) as e:
        formats.read_features(str(bad))
    assert p.returncode != 0 and str(e.value) in p.stderr, (str(e.value), p.stderr)
