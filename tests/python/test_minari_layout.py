"""crirl's Minari and D4RL output as Minari's own code reads it.

Minari is not a Debian package, so `open_like_minari` repeats, step by step,
what Minari 0.5.3's loader does with a dataset directory (the cited source:
github.com/Farama-Foundation/Minari, minari/dataset/minari_storage.py
MinariStorage.read / read_raw_metadata, minari/serialization.py
deserialize_space, minari/dataset/minari_dataset.py MinariDataset.__init__ /
parse_dataset_id / total_steps, minari/dataset/_storages/hdf5_storage.py
HDF5Storage.get_episodes / get_episode_metadata), asserting each key and
type it relies on; crirl's reader then reads the same directory back.
"""
import json
import os
import re

import numpy as np
import pytest

from crirl import formats

# minari/__init__.py supported_dataset_versions (0.5.3)
SUPPORTED_DATASET_VERSIONS = {"0.4.0", "0.4.1", "0.4.2", "0.4.3", "0.5.0", "0.5.1", "0.5.2", "0.5.3"}
# minari/dataset/minari_dataset.py
VERSION_RE = r"(?:-v(?P<version>\d+))"
DATASET_NAME_RE = r"(?:(?P<dataset>[-_\w]+?))"
NAMESPACE_RE = r"(?:(?P<namespace>[-_\w][-_\w/]*[-_\w]+)\/)"
DATASET_ID_RE = re.compile(rf"^{NAMESPACE_RE}?{DATASET_NAME_RE}{VERSION_RE}?$")


def deserialize_space(text_or_dict):
    """minari/serialization.py deserialize_space, returning (type, the keys the constructor reads)."""
    d = json.loads(text_or_dict) if isinstance(text_or_dict, str) else text_or_dict
    if d["type"] == "Discrete":
        return ("Discrete", int(d["n"]), int(d["start"]))
    if d["type"] == "Box":
        shape = tuple(d["shape"])
        low = np.array(d["low"], dtype=d["dtype"])
        high = np.array(d["high"], dtype=d["dtype"])
        assert low.shape == high.shape == shape
        return ("Box", shape, np.dtype(d["dtype"]))
    raise AssertionError(f"unexpected space {d['type']}")


def open_like_minari(data_path):
    """MinariDataset(data_path) then iterate_episodes(): the episodes as dicts."""
    import h5py
    # MinariStorage.read_raw_metadata / read
    assert os.path.isdir(data_path)
    with open(os.path.join(data_path, "metadata.json")) as f:
        metadata = json.load(f)
    assert isinstance(metadata["observation_space"], str) and isinstance(metadata["action_space"], str)
    obs_space = deserialize_space(metadata["observation_space"])
    act_space = deserialize_space(metadata["action_space"])
    assert metadata["data_format"] == "hdf5"  # get_minari_storage(metadata["data_format"])
    bool(metadata.get("jpeg_encoding", True))
    # HDF5Storage.__init__
    file_path = os.path.join(data_path, "main_data.hdf5")
    assert os.path.exists(file_path)
    # MinariDataset.__init__
    total_episodes = metadata["total_episodes"]
    episode_indices = np.arange(total_episodes)
    assert isinstance(metadata["dataset_id"], str)
    match = DATASET_ID_RE.fullmatch(metadata["dataset_id"])
    assert match, metadata["dataset_id"]
    int(match.group("version"))  # parse_dataset_id: version = int(version)
    assert isinstance(metadata["minari_version"], str)
    assert metadata["minari_version"] in SUPPORTED_DATASET_VERSIONS
    assert isinstance(metadata.get("total_steps", 0), int)
    episodes = []
    with h5py.File(file_path, "r") as file:
        total_steps = 0
        for ep_idx in episode_indices:  # get_episode_metadata -> MinariDataset.total_steps
            total_steps += dict(file[f"episode_{ep_idx}"].attrs)["total_steps"]
        assert total_steps == metadata["total_steps"]
        for ep_idx in episode_indices:  # get_episodes
            ep_group = file[f"episode_{ep_idx}"]
            assert isinstance(ep_group, h5py.Group)
            ep = {"id": ep_idx, "observations": ep_group["observations"][()], "actions": ep_group["actions"][()]}
            for key in {"rewards", "terminations", "truncations"}:
                assert isinstance(ep_group[key], h5py.Dataset)
                ep[key] = ep_group[key][:]
            steps = len(ep["rewards"])
            assert ep["observations"].shape[0] == steps + 1 and ep["actions"].shape[0] == steps
            assert ep["terminations"].dtype == bool and ep["truncations"].dtype == bool
            if obs_space[0] == "Box":
                assert ep["observations"].shape[1:] == obs_space[1]
            else:
                assert np.all((ep["observations"] >= obs_space[2]) & (ep["observations"] < obs_space[2] + obs_space[1]))
            episodes.append(ep)
    return metadata, obs_space, act_space, episodes


def test_crirl_minari_directory_opens_as_minari_reads_it(cli, taxi, tmp_path):
    out = tmp_path / "taxi-v0"
    cli("convert", taxi / "trajectories.csv", out, "--to", "minari")
    metadata, obs_space, act_space, episodes = open_like_minari(str(out / "data"))
    csv = formats.read(str(taxi / "trajectories.csv"))
    assert metadata["dataset_id"] == "taxi-v0"
    assert metadata["total_episodes"] == len(csv.states) == 50
    assert metadata["total_steps"] == csv.num_steps
    assert obs_space[0] == "Discrete" and act_space == ("Discrete", 6, 0)
    for e, states, actions, rewards, terminated in zip(episodes, csv.states, csv.actions, csv.rewards,
                                                       csv.terminated):
        np.testing.assert_array_equal(e["observations"][:-1], states)
        np.testing.assert_array_equal(e["actions"], actions)
        np.testing.assert_array_equal(e["rewards"], rewards)
        assert bool(e["terminations"][-1]) == terminated and bool(e["truncations"][-1]) == (not terminated)
        assert not e["terminations"][:-1].any() and not e["truncations"][:-1].any()
    # ... and both readers read it back to the CSV's content.
    back = formats.read(str(out))
    for a, b in zip(back.states + back.actions, csv.states + csv.actions):
        np.testing.assert_array_equal(a, b)
    cli("convert", out, tmp_path / "back.csv")
    assert (tmp_path / "back.csv").read_text() == (taxi / "trajectories.csv").read_text()


def test_continuous_minari_directory_and_missing_rewards(cli, lqg, tmp_path):
    out = tmp_path / "lqg"
    cli("convert", lqg / "trajectories.csv", out, "--to", "minari")
    metadata, obs_space, act_space, episodes = open_like_minari(str(out / "data"))
    assert metadata["dataset_id"] == "lqg-v0"
    assert obs_space == ("Box", (1,), np.dtype("float64")) and act_space[0] == "Box"
    # Data without rewards get zeros (Minari's loader reads a rewards array) marked crirl_rewards: false,
    # so that crirl reads them back without rewards.
    src = tmp_path / "t.csv"
    src.write_text("episode,t,state,action\n0,0,1,1\n0,1,2,0\n")
    cli("convert", src, tmp_path / "nr", "--to", "minari")
    metadata, _, _, episodes = open_like_minari(str(tmp_path / "nr" / "data"))
    assert metadata["crirl_rewards"] is False
    np.testing.assert_array_equal(episodes[0]["rewards"], [0.0, 0.0])
    assert formats.read(str(tmp_path / "nr")).rewards is None


def test_d4rl_output_is_d4rl_layout(cli, taxi, tmp_path):
    import h5py
    out = tmp_path / "d.h5"
    cli("convert", taxi / "trajectories.csv", out, "--to", "d4rl")
    csv = formats.read(str(taxi / "trajectories.csv"))
    with h5py.File(out, "r") as h:
        assert sorted(h.keys()) == ["actions", "observations", "rewards", "terminals", "timeouts"]
        n = csv.num_steps
        assert h["observations"].shape == (n,) and h["actions"].shape == (n,) and h["rewards"].shape == (n,)
        ends = np.cumsum([len(a) for a in csv.actions]) - 1
        done = h["terminals"][()] | h["timeouts"][()]
        np.testing.assert_array_equal(np.flatnonzero(done), ends)
        np.testing.assert_array_equal(h["terminals"][()][ends], csv.terminated)
        np.testing.assert_array_equal(h["observations"][()], np.concatenate(csv.states))
    cli("convert", out, tmp_path / "back.csv")
    assert (tmp_path / "back.csv").read_text() == (taxi / "trajectories.csv").read_text()


def taxi_v3_directory(taxi, path):
    """crirl's Taxi demonstrations as a Minari dataset of gymnasium's Taxi-v3 (Discrete(500) states, no
    absorbing state: the same encoding ((row * 5 + col) * 5 + passenger) * 4 + destination), written as
    Minari writes it (bad_files.minari_dir)."""
    from bad_files import TAXI_V3_SPACES, minari_dir
    d = formats.read(str(taxi / "trajectories.csv"))
    episodes = []
    for s, a, r, t in zip(d.states, d.actions, d.rewards, d.terminated):
        assert s.max() < 500
        term, trunc = np.zeros(len(a), bool), np.zeros(len(a), bool)
        (term if t else trunc)[-1] = True
        episodes.append({"observations": np.append(s, s[-1]), "actions": a, "rewards": r, "terminations": term,
                         "truncations": trunc})
    minari_dir(episodes, *TAXI_V3_SPACES, dataset_id="gymnasium/Taxi-expert-v0")(str(path))
    return d


def test_taxi_v3_directory_as_crirls_501_state_taxi(cli, taxi, tmp_path, client, server):
    tv3 = tmp_path / "taxi-v3"
    csv = taxi_v3_directory(taxi, tv3)
    features = ["--features", taxi / "features.csv"]
    # Without the absorbing state the file's 500 states stand; 501 alone is refused with the fix.
    p = cli("solve", "--trajectories", tv3, "--num-states", 501, *features, check=False)
    assert p.returncode == 3
    assert ("the file declares 500 states, --num-states says 501 (with --absorbing-state 500 the extra state is "
            "the absorbing one)") in p.stderr
    with pytest.raises(formats.FormatError, match="with --absorbing-state 500"):
        formats.read(str(tv3), num_states=501)
    d = formats.read(str(tv3), num_states=501, absorbing_state=500)
    assert d.num_states == 501 and d.num_steps == csv.num_steps
    # solve: the 501-state table equals the one solved from crirl's own CSV with the same flags.
    flags = ["--num-states", 501, "--num-actions", 6, "--absorbing-state", 500, *features, "--quiet"]
    cli("solve", "--trajectories", tv3, *flags, "--table", tmp_path / "r501.csv")
    cli("solve", "--trajectories", taxi / "trajectories.csv", *flags, "--table", tmp_path / "csv501.csv")
    assert (tmp_path / "r501.csv").read_text() == (tmp_path / "csv501.csv").read_text()
    cli("solve", "--trajectories", tv3, *features, "--quiet", "--table", tmp_path / "r500.csv")
    rows500 = (tmp_path / "r500.csv").read_text().splitlines()
    assert len(rows500) == 1 + 500
    # plot taxi and eval take the 500-row table as the 501-row one with a zero absorbing row.
    for rows in ("r500", "r501"):
        cli("plot", "taxi", "--table", tmp_path / f"{rows}.csv", "--out", tmp_path / f"{rows}.svg")
    assert (tmp_path / "r500.svg").stat().st_size > 0
    short = tmp_path / "short.csv"
    short.write_text("\n".join(rows500[:-1]) + "\n")
    p = cli("plot", "taxi", "--table", short, "--out", tmp_path / "x.svg", check=False)
    assert p.returncode == 3 and "reward table is 499 x 6, Taxi needs 500 or 501 x 6" in p.stderr, p.stderr
    for rows in ("r500", "r501"):
        cli("eval", "--env", "taxi", "--table", tmp_path / f"{rows}.csv", "--runs", 1, "--iterations", 3,
            "--out", tmp_path / f"eval_{rows}")
    summaries = [json.loads((tmp_path / f"eval_{rows}" / "summary.json").read_text()) for rows in ("r500", "r501")]
    for s in summaries:
        s.pop("settings", None)
        s.pop("seconds", None)
    assert summaries[0] == summaries[1]
    # run (remote) without the flags: the 501-row features are refused locally with the fix.
    p = cli("run", "--server", server, "--trajectories", tv3, *features, "--quiet", check=False)
    assert p.returncode == 3, p.stderr
    assert ("has 501 rows, the data 500 states (a file of Discrete(500) states: pass --num-states 501 "
            "--absorbing-state 500 to add the absorbing state)") in p.stderr, p.stderr
    # run (remote) and Python's Client.run: the same 501-state upload, the same dataset id, the same table.
    out = tmp_path / "remote"
    cli("run", "--server", server, "--trajectories", tv3,
        "--num-states", 501, "--num-actions", 6, "--absorbing-state", 500, *features, "--quiet",
        "--table", out.with_suffix(".csv"), check=True)
    result = client.run(str(tv3), num_states=501, num_actions=6, absorbing_state=500,
                        features=str(taxi / "features.csv"))
    assert result.reward_table.shape == (501, 6)
    remote = np.loadtxt(out.with_suffix(".csv"), delimiter=",", skiprows=1)[:, 1:]
    np.testing.assert_allclose(result.reward_table, remote, rtol=0, atol=0)
    local = np.loadtxt(tmp_path / "r501.csv", delimiter=",", skiprows=1)[:, 1:]
    np.testing.assert_allclose(remote, local, rtol=1e-9, atol=1e-12)
