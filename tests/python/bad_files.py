"""One table of bad trajectory files, read by the C++ readers (through
`crirl convert`) and by crirl.formats: both must refuse each file with the
same message (test_formats.py). GOOD lists files both must accept with the
same content (Minari's (T+1, 1) integer observations, D4RL's float32
terminals, ...).

Each entry: (name, file name, writer(path), CLI flags, formats.read
keywords). Writers make the file at `path`; text formats are inline.
"""
import numpy as np


def text(content):
    def write(path):
        with open(path, "w", encoding="utf-8") as f:
            f.write(content)
    return write


def h5(build):
    def write(path):
        import h5py
        with h5py.File(path, "w") as h:
            build(h)
    return write


def npz(**arrays):
    def write(path):
        with open(path, "wb") as f:
            np.savez(f, **arrays)
    return write


def minari(obs, acts, rews=None, terms=None, obs_space=None, act_space=None, episodes=1):
    def build(h):
        if obs_space:
            h.attrs["observation_space"] = obs_space
        if act_space:
            h.attrs["action_space"] = act_space
        for e in range(episodes):
            g = h.create_group(f"episode_{e}")
            g["observations"] = obs
            g["actions"] = acts
            if rews is not None:
                g["rewards"] = rews
            if terms is not None:
                g["terminations"] = terms
    return h5(build)


def lzf_minari(filter_id=None):
    """A Minari file whose datasets h5py compressed with LZF (compression="lzf"); with `filter_id`, the
    filter pipeline messages are patched to name an unknown filter `filter_id` called "lzx" (an object
    header of h5py's default version 1 has no checksum), as a file from a plugin this machine lacks."""
    def write(path):
        import h5py
        with h5py.File(path, "w") as h:
            g = h.create_group("episode_0")
            g.create_dataset("observations", data=np.arange(41) % 7, compression="lzf")
            g.create_dataset("actions", data=np.arange(40) % 3, compression="lzf")
            g.create_dataset("rewards", data=np.linspace(0, 1, 40), compression="lzf")
        if filter_id is not None:
            data = open(path, "rb").read()
            lzf = (32000).to_bytes(2, "little") + b"\x08\x00\x01\x00\x03\x00lzf\x00"
            assert data.count(lzf) == 3, data.count(lzf)
            data = data.replace(lzf, filter_id.to_bytes(2, "little") + b"\x08\x00\x01\x00\x03\x00lzx\x00")
            open(path, "wb").write(data)
    return write


TAXI_V3_SPACES = ('{"type": "Discrete", "dtype": "int64", "start": 0, "n": 500}',
                  '{"type": "Discrete", "dtype": "int64", "start": 0, "n": 6}')


def minari_dir(episodes, obs_space, act_space, subdir="data", metadata=None, v04=False, dataset_id="crirl/test-v0"):
    """A Minari dataset directory as Minari 0.5's own code writes it (minari/dataset/minari_storage.py
    MinariStorage.new + update_metadata, minari/utils.py _generate_dataset_metadata,
    minari/dataset/_storages/hdf5_storage.py update_episodes): <path>/data/metadata.json (json.dump of
    total_episodes, total_steps, data_format, jpeg_encoding, the serialised spaces, dataset_id,
    minari_version, ...) and <path>/data/main_data.hdf5 (track_order; episode_<id> groups with attributes
    id and total_steps; chunked, resizable datasets observations, actions, rewards, terminations,
    truncations; a Dict observation space as a group of arrays). `episodes`: a list of dicts of arrays
    (observations may be a dict). v04: Minari 0.4 instead (no metadata.json, the same keys as root
    attributes). `metadata` overrides keys; `subdir` None writes data/ itself at <path>."""
    def write(path):
        import json
        import os
        import h5py
        data_dir = os.path.join(path, subdir) if subdir else path
        os.makedirs(data_dir)
        total_steps = sum(len(e["actions"]) for e in episodes)
        meta = {"total_episodes": len(episodes), "total_steps": total_steps, "data_format": "hdf5",
                "jpeg_encoding": True, "observation_space": obs_space, "action_space": act_space,
                "dataset_id": dataset_id, "algorithm_name": "expert", "minari_version": "0.5.3",
                "dataset_size": 0.1}
        meta.update(metadata or {})
        meta = {k: v for k, v in meta.items() if v is not None}
        if not v04:
            with open(os.path.join(data_dir, "metadata.json"), "w") as f:
                json.dump(meta, f)

        def add(group, key, data):
            if isinstance(data, dict):
                sub = group.create_group(key)
                for k, v in data.items():
                    add(sub, k, v)
                return
            data = np.asarray(data)
            group.create_dataset(key, data=data, chunks=True, maxshape=(None, *data.shape[1:]))

        with h5py.File(os.path.join(data_dir, "main_data.hdf5"), "a", track_order=True) as h:
            if v04:
                h.attrs.update({k: v for k, v in meta.items() if not isinstance(v, bool)})
            for i, e in enumerate(episodes):
                g = h.create_group(f"episode_{i}")
                g.attrs["id"] = i
                g.attrs["total_steps"] = len(e["actions"])
                steps = len(e["actions"])
                full = {"rewards": np.zeros(steps), "terminations": np.zeros(steps, bool),
                        "truncations": np.zeros(steps, bool)}
                full.update(e)
                for key in ("observations", "actions", "rewards", "terminations", "truncations"):
                    add(g, key, full[key])
    return write


def taxi_episodes():
    """Two Taxi-v3-shaped episodes: ids in [0, 500), the second terminated."""
    return [{"observations": np.array([328, 428, 328, 228]), "actions": np.array([0, 1, 3]),
             "rewards": np.array([-1.0, -1.0, -1.0]), "truncations": np.array([False, False, True])},
            {"observations": np.array([86, 186, 85]), "actions": np.array([0, 4]), "rewards": np.array([-1.0, 20.0]),
             "terminations": np.array([False, True])}]


DICT_SPACE = ('{"type": "Dict", "subspaces": {"achieved_goal": {"type": "Box", "dtype": "float64", "shape": [2], '
              '"low": [-Infinity, -Infinity], "high": [Infinity, Infinity]}, "observation": {"type": "Box", '
              '"dtype": "float64", "shape": [2], "low": [-Infinity, -Infinity], "high": [Infinity, Infinity]}}}')
BOX1 = '{"type": "Box", "dtype": "float32", "shape": [1], "low": [-1.0], "high": [1.0]}'


def dict_episodes():
    return [{"observations": {"achieved_goal": np.zeros((3, 2)), "observation": np.arange(6.0).reshape(3, 2)},
             "actions": np.array([[0.5], [-0.5]], np.float32), "rewards": np.array([1.0, 2.0])}]


def d4rl(**arrays):
    def build(h):
        for k, v in arrays.items():
            h[k] = v
    return h5(build)


DISCRETE10 = '{"type": "Discrete", "n": 10, "start": 0}'
DISCRETE3 = '{"type": "Discrete", "n": 3}'
BOX = '{"type": "Box", "shape": [1], "low": [-Infinity], "high": [Infinity], "dtype": "float64"}'
DICT = '{"type": "Dict", "subspaces": {"position": {"type": "Box"}, "goal": {"type": "Box"}}}'
HDR = "episode,t,state,action,reward,done\n"
CHDR = "episode,t,state_0,action_0,reward,done\n"

BAD = [
    # ---- crirl's finite CSV
    ("csv-not-an-integer", "a.csv", text("episode,t,state,action\n0,0,1,x\n"), [], {}),
    ("csv-done-not-last", "a.csv", text(HDR + "0,0,1,1,0,1\n0,1,2,0,0,0\n"), [], {}),
    ("csv-episode-reappears", "a.csv", text(HDR + "0,0,1,1,0,0\n1,0,1,1,0,0\n0,1,1,1,0,0\n"), [], {}),
    ("csv-t-skips", "a.csv", text(HDR + "0,0,1,1,0,0\n0,2,1,1,0,0\n"), [], {}),
    ("csv-first-t-not-zero", "a.csv", text(HDR + "0,1,1,1,0,0\n"), [], {}),
    ("csv-negative-state", "a.csv", text(HDR + "0,0,-1,1,0,0\n"), [], {}),
    ("csv-state-out-of-range", "a.csv", text(HDR + "0,0,3,1,0,0\n"), ["--num-states", 3], {"num_states": 3}),
    ("csv-action-out-of-range", "a.csv", text(HDR + "0,0,1,2,0,0\n"), ["--num-actions", 2], {"num_actions": 2}),
    ("csv-nan-reward", "a.csv", text(HDR + "0,0,1,1,nan,0\n"), [], {}),
    ("csv-inf-reward", "a.csv", text(HDR + "0,0,1,1,-inf,0\n"), [], {}),
    ("csv-real-state", "a.csv", text(HDR + "0,0,1.5,1,0,0\n"), [], {}),
    ("csv-done-2", "a.csv", text(HDR + "0,0,1,1,0,2\n"), [], {}),
    ("csv-unknown-column", "a.csv", text("episode,t,state,action,obs\n0,0,1,1,3\n"), [], {}),
    ("csv-header-is-data", "a.csv", text("0,0,1,1\n"), [], {}),
    ("csv-missing-column", "a.csv", text("episode,t,state\n0,0,1\n"), [], {}),
    ("csv-duplicate-column", "a.csv", text("episode,t,state,action,state\n0,0,1,1,1\n"), [], {}),
    ("csv-missing-field", "a.csv", text(HDR + "0,0,1,1,0\n"), [], {}),
    ("csv-extra-field", "a.csv", text(HDR + "0,0,1,1,0,0,7\n"), [], {}),
    ("csv-only-header", "a.csv", text(HDR), [], {}),
    ("csv-empty", "a.csv", text("# nothing\n\n"), [], {}),
    ("csv-state-too-big", "a.csv", text(HDR + "0,0,3000000000,1,0,0\n"), [], {}),
    ("csv-bad-gamma", "a.csv", text(HDR + "0,0,1,1,0,0\n"), ["--gamma", 1.5], {"gamma": 1.5}),
    ("csv-mapped-column-absent", "a.csv", text(HDR + "0,0,1,1,0,0\n"), ["--column", "state=obs"],
     {"columns": {"state": "obs"}}),
    ("tsv-with-comma", "a.tsv", text("episode\tt\tstate\taction\n0\t0\t1,2\t1\n"), [], {}),
    # ---- crirl's continuous CSV
    ("ccsv-nan-state", "c.csv", text(CHDR + "0,0,nan,1,0,0\n"), [], {}),
    ("ccsv-gap", "c.csv", text("episode,t,state_1,action_0\n0,0,1,1\n"), [], {}),
    ("ccsv-finite-column", "c.csv", text("episode,t,state,action_0\n0,0,1,1\n"), [], {}),
    ("ccsv-leading-zero", "c.csv", text("episode,t,state_01,action_0\n0,0,1,1\n"), [], {}),
    ("ccsv-no-actions", "c.csv", text("episode,t,state_0\n0,0,1\n"), [], {}),
    ("ccsv-done-not-last", "c.csv", text(CHDR + "0,0,1,1,0,1\n0,1,1,1,0,0\n"), [], {}),
    ("ccsv-kind-finite", "c.csv", text(CHDR + "0,0,1,1,0,0\n"), ["--kind", "finite"], {"kind": "finite"}),
    # ---- JSON Lines
    ("jsonl-not-json", "a.jsonl", text('{"episode": 0, "t": 0, "state": 1, "action": 1}\nnope\n'), [], {}),
    ("jsonl-nan", "a.jsonl", text('{"episode": 0, "t": 0, "state": NaN, "action": 1}\n'), [], {}),
    ("jsonl-unknown-key", "a.jsonl", text('{"episode": 0, "t": 0, "state": 1, "action": 1, "obs": 2}\n'), [], {}),
    ("jsonl-t-skips", "a.jsonl", text('{"episode": 0, "t": 0, "state": 1, "action": 1}\n'
                                      '{"episode": 0, "t": 2, "state": 1, "action": 1}\n'), [], {}),
    ("jsonl-done-not-last", "a.jsonl", text('{"episode": 0, "t": 0, "state": 1, "action": 1, "done": true}\n'
                                            '{"episode": 0, "t": 1, "state": 1, "action": 1}\n'), [], {}),
    ("jsonl-negative-action", "a.jsonl", text('{"states": [0, 1], "actions": [1, -1], "terminated": true}\n'), [], {}),
    ("jsonl-missing-key", "a.jsonl", text('{"episode": 0, "t": 0, "state": 1}\n'), [], {}),
    ("jsonl-reward-on-some-steps", "a.jsonl", text('{"episode": 0, "t": 0, "state": 1, "action": 1}\n'
                                                   '{"episode": 0, "t": 1, "state": 1, "action": 1, "reward": 1}\n'),
     [], {}),
    ("jsonl-bad-format", "a.jsonl", text('{"format": "other"}\n{"states": [0], "actions": [1]}\n'), [], {}),
    ("jsonl-declared-size", "a.jsonl", text('{"format": "crirl.trajectories.v1", "num_states": 2}\n'
                                            '{"states": [0, 5], "actions": [1, 1]}\n'), [], {}),
    ("jsonl-mixed", "a.jsonl", text('{"states": [0], "actions": [1]}\n'
                                    '{"episode": 0, "t": 0, "state": 1, "action": 1}\n'), [], {}),
    ("jsonl-real-state-int-action", "a.jsonl", text('{"states": [0.5, 1.5], "actions": [1, 0]}\n'), [], {}),
    # ---- Minari / D4RL HDF5
    ("minari-nan-observation", "m.h5", minari(np.array([[0.0], [np.nan], [1.0]]), np.array([[0.1], [0.2]])), [], {}),
    ("minari-negative-state", "m.h5", minari(np.array([0, -1, 2]), np.array([1, 1]), obs_space=DISCRETE10,
                                             act_space=DISCRETE3), [], {}),
    ("minari-state-out-of-range", "m.h5", minari(np.array([0, 12, 2]), np.array([1, 1]), obs_space=DISCRETE10,
                                                 act_space=DISCRETE3), [], {}),
    ("minari-terminated-early", "m.h5", minari(np.array([0, 1, 2]), np.array([1, 1]),
                                               terms=np.array([True, False])), [], {}),
    ("minari-real-obs-int-actions", "m.h5", minari(np.array([[0.5], [1.5], [2.5]]), np.array([1, 0])), [], {}),
    ("minari-dict-space", "m.h5", minari(np.array([0, 1]), np.array([1]), obs_space=DICT), [], {}),
    ("minari-dict-observations", "m.h5", h5(lambda h: (
        h.create_group("episode_0/observations").create_dataset("position", data=np.zeros(3)),
        h["episode_0"].create_dataset("actions", data=np.zeros(2)))), [], {}),
    ("minari-obs-rows", "m.h5", minari(np.array([0, 1, 2, 3, 4]), np.array([1, 1])), [], {}),
    ("minari-size-disagrees", "m.h5", minari(np.array([0, 1, 2]), np.array([1, 1]), obs_space=DISCRETE10,
                                             act_space=DISCRETE3), ["--num-states", 11], {"num_states": 11}),
    ("minari-nan-reward", "m.h5", minari(np.array([0, 1, 2]), np.array([1, 1]), rews=np.array([0.0, np.inf])),
     [], {}),
    ("d4rl-rewards-shape", "d.h5", d4rl(observations=np.zeros((3, 1)), actions=np.zeros((3, 1)),
                                       rewards=np.zeros(2)), [], {}),
    ("d4rl-obs-rows", "d.h5", d4rl(observations=np.zeros((4, 1)), actions=np.zeros((3, 1))), [], {}),
    ("d4rl-inf-action", "d.h5", d4rl(observations=np.zeros((3, 1)), actions=np.array([[0.0], [np.inf], [0.0]]),
                                     terminals=np.array([0, 0, 1], np.float32)), [], {}),
    ("h5-neither-layout", "x.h5", d4rl(foo=np.zeros(3)), [], {}),
    ("h5-not-hdf5", "x.h5", text("episode,t,state,action\n"), [], {}),
    ("h5-unknown-filter", "m.h5", lzf_minari(filter_id=32099), [], {}),
    # ---- imitation npz
    ("npz-missing-terminal", "i.npz", npz(obs=np.zeros(3, np.int64), acts=np.zeros(2, np.int64),
                                          indices=np.zeros(0, np.int64)), [], {}),
    ("npz-obs-rows", "i.npz", npz(obs=np.zeros(2, np.int64), acts=np.zeros(2, np.int64),
                                  indices=np.zeros(0, np.int64), terminal=np.array([True])), [], {}),
    ("npz-negative-action", "i.npz", npz(obs=np.array([0, 1, 2]), acts=np.array([1, -1]),
                                         indices=np.zeros(0, np.int64), terminal=np.array([True])), [], {}),
    ("npz-bad-split", "i.npz", npz(obs=np.arange(5), acts=np.zeros(3, np.int64), indices=np.array([7]),
                                   terminal=np.array([True, True])), [], {}),
    ("npz-not-zip", "i.npz", text("hello"), [], {}),
    ("npz-real-obs-int-acts", "i.npz", npz(obs=np.array([0.5, 1.5, 2.5]), acts=np.array([1, 0]),
                                           indices=np.zeros(0, np.int64), terminal=np.array([False])), [], {}),
    ("npz-rews-rows", "i.npz", npz(obs=np.array([0, 1, 2]), acts=np.array([1, 0]), rews=np.zeros(3),
                                   indices=np.zeros(0, np.int64), terminal=np.array([False])), [], {}),
    ("npz-terminal-count", "i.npz", npz(obs=np.array([0, 1, 2]), acts=np.array([1, 0]),
                                        indices=np.zeros(0, np.int64), terminal=np.array([False, True])), [], {}),
    ("minari-rank3", "m.h5", minari(np.zeros((3, 2, 2)), np.zeros((2, 1))), [], {}),
    ("minari-columns-differ", "m.h5", h5(lambda h: [h.create_dataset(f"episode_{i}/{k}", data=v) for i, cols in
                                                    enumerate((1, 2)) for k, v in
                                                    (("observations", np.zeros((3, cols))),
                                                     ("actions", np.zeros((2, 1))))]), [], {}),
    ("minari-bad-space-json", "m.h5", minari(np.array([0, 1]), np.array([1]), obs_space="{not json"), [], {}),
    ("minari-discrete-without-n", "m.h5", minari(np.array([0, 1]), np.array([1]),
                                                 obs_space='{"type": "Discrete"}'), [], {}),
    ("minari-kind-finite-box", "m.h5", minari(np.array([[0.5], [1.5]]), np.array([[0.1]])), ["--kind", "finite"],
     {"kind": "finite"}),
    ("minari-empty-episode", "m.h5", minari(np.zeros(1, np.int64), np.zeros(0, np.int64)), [], {}),
    ("jsonl-episode-shapes", "a.jsonl", text('{"states": [[0.5, 1], [1.5]], "actions": [[1.0], [0.0]]}\n'), [], {}),
    ("jsonl-bad-flag", "a.jsonl", text('{"states": [0], "actions": [1], "terminated": 2}\n'), [], {}),
    ("jsonl-only-header", "a.jsonl", text('{"format": "crirl.trajectories.v1", "gamma": 0.9}\n'), [], {}),
    ("jsonl-reward-missing-later", "a.jsonl", text('{"episode": 0, "t": 0, "state": 1, "action": 1, "reward": 1}\n'
                                                   '{"episode": 0, "t": 1, "state": 1, "action": 1}\n'), [], {}),
    ("jsonl-episode-reappears", "a.jsonl", text('{"episode": 0, "t": 0, "state": 1, "action": 1}\n'
                                                '{"episode": 1, "t": 0, "state": 1, "action": 1}\n'
                                                '{"episode": 0, "t": 1, "state": 1, "action": 1}\n'), [], {}),
    # ---- Minari dataset directories (as Minari 0.5 writes them)
    ("minari-dir-arrow", "ds", minari_dir(taxi_episodes(), *TAXI_V3_SPACES, metadata={"data_format": "arrow"}), [],
     {}),
    ("minari-dir-total-episodes", "ds", minari_dir(taxi_episodes(), *TAXI_V3_SPACES, metadata={"total_episodes": 3}),
     [], {}),
    ("minari-dir-space-not-a-string", "ds", minari_dir(taxi_episodes(), *TAXI_V3_SPACES,
                                                       metadata={"observation_space": {"type": "Discrete"}}), [], {}),
    ("minari-dir-state-out-of-range", "ds", minari_dir(taxi_episodes(), '{"type": "Discrete", "n": 300}',
                                                       TAXI_V3_SPACES[1]), [], {}),
    ("minari-dir-empty", "ds", lambda path: __import__("os").makedirs(path), [], {}),
    ("minari-dir-dict-without-key", "ds", minari_dir(dict_episodes(), DICT_SPACE, BOX1), [], {}),
    ("minari-dir-obs-key-unknown", "ds", minari_dir(dict_episodes(), DICT_SPACE, BOX1), ["--obs-key", "goal"],
     {"obs_key": "goal"}),
    ("minari-dir-obs-key-not-dict", "ds", minari_dir(taxi_episodes(), *TAXI_V3_SPACES), ["--obs-key", "observation"],
     {"obs_key": "observation"}),
    ("minari-obs-key-group-missing", "m.h5", h5(lambda h: (
        h.create_dataset("episode_0/observations/achieved_goal", data=np.zeros((2, 1))),
        h.create_dataset("episode_0/actions", data=np.zeros((1, 1))))), ["--obs-key", "observation"],
     {"obs_key": "observation"}),
    ("csv-obs-key", "a.csv", text(HDR + "0,0,1,1,0,0\n"), ["--obs-key", "observation"], {"obs_key": "observation"}),
    ("csv-bad-format-flag", "a.csv", text(HDR), ["--format", "parquet"], {"format": "parquet"}),
    ("unknown-extension", "a.parquet", text(HDR), [], {}),
]

GOOD = [
    ("minari-dir-taxi-v3", "ds", minari_dir(taxi_episodes(), *TAXI_V3_SPACES), [], {}),
    ("minari-dir-data-subdir-given", "ds", minari_dir(taxi_episodes(), *TAXI_V3_SPACES, subdir=None), [], {}),
    ("minari-0.4-root-attributes", "ds", minari_dir(taxi_episodes(), *TAXI_V3_SPACES, v04=True), [], {}),
    ("minari-dir-dict-obs-key", "ds", minari_dir(dict_episodes(), DICT_SPACE, BOX1), ["--obs-key", "observation"],
     {"obs_key": "observation"}),
    ("minari-lzf", "m.h5", lzf_minari(), [], {}),
    ("minari-int-obs-column", "m.h5", minari(np.array([[0], [1], [2]]), np.array([1, 1]), rews=np.array([0.0, 1.0]),
                                             terms=np.array([False, True]), episodes=2), [], {}),
    ("d4rl-float32-terminals", "d.h5", d4rl(observations=np.array([0, 1, 2, 0, 1]), actions=np.array([1, 1, 0, 1, 1]),
                                            rewards=np.arange(5.0), terminals=np.array([0, 0, 1, 0, 0], np.float32),
                                            timeouts=np.array([0, 0, 0, 0, 1], np.float32)), [], {}),
    ("minari-box-spaces-int-data", "m.h5", minari(np.array([[0], [1], [2]]), np.array([[1], [1]]), obs_space=BOX,
                                                  act_space=BOX), [], {}),
    ("minari-discrete-start", "m.h5", minari(np.array([5, 6, 7]), np.array([1, 2]),
                                             obs_space='{"type": "Discrete", "n": 3, "start": 5}',
                                             act_space='{"type": "Discrete", "n": 3, "start": 0}'), [], {}),
    ("jsonl-steps", "a.jsonl", text('{"episode": 4, "t": 0, "state": 1, "action": 1, "reward": 0.5}\n'
                                    '{"episode": 4, "t": 1, "state": 2, "action": 0, "reward": 1, "done": 1}\n'
                                    '{"episode": 9, "t": 0, "state": 0, "action": 1, "reward": 2}\n'), [], {}),
    ("csv-pandas-index", "a.csv", text(",episode,t,state,action\n0,0,0,1,1\n1,0,1,2,0\n"), [], {}),
    ("tsv", "a.tsv", text("episode\tt\tstate\taction\treward\n0\t0\t1\t1\t0.5\n0\t1\t2\t0\t1\n"), [], {}),
    ("ccsv-kind-continuous-scalar", "a.csv", text("episode,t,state,action\n0,0,1,1\n0,1,2,0\n"),
     ["--kind", "continuous"], {"kind": "continuous"}),
    ("jsonl-continuous-episodes", "a.jsonl", text('{"states": [[0.5, 1], [1.5, 2]], "actions": [[1.0], [0.0]], '
                                                  '"rewards": [1, 2.5], "terminated": true}\n'), [], {}),
    ("d4rl-int-obs", "d.h5", d4rl(observations=np.array([[0], [1], [2]]), actions=np.array([1, 0, 1]),
                                  terminals=np.array([False, False, True])), [], {}),
    ("npz-continuous", "i.npz", npz(obs=np.array([[0.0], [1.0], [2.0], [5.0], [6.0]]),
                                    acts=np.array([[0.5], [0.5], [1.0]]), indices=np.array([2]),
                                    terminal=np.array([True, False]), rews=np.array([1.0, 2.0, 3.0])), [], {}),
    ("csv-gym-names", "a.csv", text("episode_id,step,observation,action,terminated,truncated\n0,0,1,1,0,0\n"
                                    "0,1,2,0,1,0\n"),
     ["--column", "episode=episode_id", "--column", "t=step", "--column", "state=observation",
      "--column", "done=terminated", "--column", "-=truncated"],
     {"columns": {"episode": "episode_id", "t": "step", "state": "observation", "done": "terminated",
                  "-": "truncated"}}),
]
