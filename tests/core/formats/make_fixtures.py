#!/usr/bin/env python3
"""Writes the fixtures of dataset_reader_test.cc into OUTDIR with h5py and
numpy (Debian's python3-h5py, python3-numpy), the way Minari, D4RL and
imitation write their files, plus crirl CSVs of the same data (repr() is the
shortest round-trip form, so the CSV reader must give the same bits) and
broken files.

Usage: make_fixtures.py OUTDIR
"""
import collections
import json
import os
import sys

import h5py
import numpy as np

OUT = sys.argv[1]
os.makedirs(OUT, exist_ok=True)
rng = np.random.default_rng(12)
NUM_STATES, NUM_ACTIONS = 10, 3

# ---- finite data: 4 episodes, rewards with many digits; episode 1 terminated.
LENGTHS = [5, 3, 7, 1]
TERMINATED = [False, True, False, False]
finite = []
for length in LENGTHS:
    s = rng.integers(0, NUM_STATES, size=length)
    a = rng.integers(0, NUM_ACTIONS, size=length)
    r = rng.normal(size=length) / 3.0
    finite.append((s, a, r))


def path(name):
    return os.path.join(OUT, name)


Step = collections.namedtuple("Step", "e t s a r last done")


def steps(episodes, terminated):
    """Every step in order: episode e, time t, state, action, reward, whether
    it is the episode's last, and whether it ends a terminated episode."""
    for e, (s, a, r) in enumerate(episodes):
        for t in range(len(s)):
            last = t == len(s) - 1
            yield Step(e, t, s[t], a[t], r[t], last, bool(terminated[e] and last))


def write_lines(name, lines, header=None):
    """A text file of `header` (if any) and `lines`, one a line."""
    with open(path(name), "w") as f:
        if header is not None:
            f.write(header + "\n")
        for line in lines:
            f.write(line + "\n")


write_lines("finite.csv", (f"{x.e},{x.t},{x.s},{x.a},{x.r!r},{int(x.done)}"
                           for x in steps(finite, TERMINATED)),
            header="episode,t,state,action,reward,done")
# Gym-style CSV: pandas index column, other names, an extra truncated column.
write_lines("finite_gym.csv",
            (f"{i},{x.e},{x.t},{x.s},{x.a},{x.r!r},{int(x.done)},{int(x.last and not x.done)}"
             for i, x in enumerate(steps(finite, TERMINATED))),
            header=",episode_id,step,observation,action,reward,terminated,truncated")
write_lines("finite.tsv", (f"{x.e}\t{x.t}\t{x.s}\t{x.a}\t{x.r!r}\t{int(x.done)}"
                           for x in steps(finite, TERMINATED)),
            header="episode\tt\tstate\taction\treward\tdone")


def discrete(n):
    return json.dumps({"type": "Discrete", "dtype": "int64", "start": 0, "n": n})


def box(dim):
    return json.dumps({"type": "Box", "dtype": "float32", "shape": [dim],
                       "low": [-np.inf] * dim, "high": [np.inf] * dim})


def write_minari(name, episodes, terminated, obs_space, act_space, final_obs):
    with h5py.File(path(name), "w") as h:
        h.attrs["observation_space"] = obs_space
        h.attrs["action_space"] = act_space
        h.attrs["total_episodes"] = len(episodes)
        for i, (s, a, r) in enumerate(episodes):
            g = h.create_group(f"episode_{i}")
            g.attrs["id"] = i
            g.create_dataset("observations", data=np.concatenate([s, final_obs(s)]))
            g.create_dataset("actions", data=a)
            g.create_dataset("rewards", data=r)
            term = np.zeros(len(a), dtype=bool)
            trunc = np.zeros(len(a), dtype=bool)
            term[-1] = terminated[i]
            trunc[-1] = not terminated[i]
            g.create_dataset("terminations", data=term)
            g.create_dataset("truncations", data=trunc)


def write_d4rl(name, episodes, terminated, cast=None, timeout_last=True):
    obs = np.concatenate([e[0] for e in episodes])
    acts = np.concatenate([e[1] for e in episodes])
    rews = np.concatenate([e[2] for e in episodes])
    terminals = np.zeros(len(acts), dtype=bool)
    timeouts = np.zeros(len(acts), dtype=bool)
    end = 0
    for i, e in enumerate(episodes):
        end += len(e[1])
        if terminated[i]:
            terminals[end - 1] = True
        elif timeout_last or i + 1 < len(episodes):
            timeouts[end - 1] = True
    if cast is not None:
        obs, acts, rews = obs.astype(cast), acts.astype(cast), rews.astype(cast)
    with h5py.File(path(name), "w") as h:
        h.create_dataset("observations", data=obs)
        h.create_dataset("actions", data=acts)
        h.create_dataset("rewards", data=rews)
        h.create_dataset("terminals", data=terminals)
        h.create_dataset("timeouts", data=timeouts)


def write_imitation(name, episodes, terminated, final_obs, compressed=True):
    condensed = {
        "obs": np.concatenate([np.concatenate([s, final_obs(s)]) for s, _, _ in episodes]),
        "acts": np.concatenate([a for _, a, _ in episodes]),
        "infos": np.array([{} for _, a, _ in episodes for _ in range(len(a))], dtype=object),
        "terminal": np.array(terminated),
        "rews": np.concatenate([r for _, _, r in episodes]),
        "indices": np.cumsum([len(a) for _, a, _ in episodes[:-1]]),
    }
    (np.savez_compressed if compressed else np.savez)(path(name), **condensed)


write_minari("finite_minari.h5", finite, TERMINATED, discrete(NUM_STATES), discrete(NUM_ACTIONS),
             lambda s: s[-1:])
write_d4rl("finite_d4rl.hdf5", finite, TERMINATED, timeout_last=False)
write_imitation("finite.npz", finite, TERMINATED, lambda s: s[-1:])

write_lines("finite_steps.jsonl",
            (json.dumps({"episode": x.e, "t": x.t, "state": int(x.s), "action": int(x.a),
                         "reward": float(x.r), "done": x.done})
             for x in steps(finite, TERMINATED)))
with open(path("finite_episodes.jsonl"), "w") as f:
    for e, (s, a, r) in enumerate(finite):
        f.write(json.dumps({"states": s.tolist(), "actions": a.tolist(), "rewards": r.tolist(),
                            "terminated": TERMINATED[e]}) + "\n")
# Gym-like keys, mapped with --column.
with open(path("finite_obs.jsonl"), "w") as f:
    for e, (s, a, r) in enumerate(finite):
        f.write(json.dumps({"obs": s.tolist(), "acts": a.tolist(), "rews": r.tolist(),
                            "terminated": TERMINATED[e], "info": {"seed": e}}) + "\n")

# ---- continuous data: state_dim 2, action_dim 1, float32-representable
# values (D4RL stores float32), episode 2 terminated.
C_LENGTHS = [4, 6, 2]
C_TERMINATED = [False, False, True]
cont = []
for length in C_LENGTHS:
    s = rng.normal(size=(length, 2)).astype(np.float32).astype(np.float64)
    a = rng.normal(size=(length, 1)).astype(np.float32).astype(np.float64)
    r = rng.normal(size=length).astype(np.float32).astype(np.float64)
    cont.append((s, a, r))

# The same rows under crirl's column names and under observation-style ones.
for name, header in [("continuous.csv", "episode,t,state_0,state_1,action_0,reward,done"),
                     ("continuous_obs.csv", "episode,t,obs_0,obs_1,act_0,reward,done")]:
    write_lines(name, (f"{x.e},{x.t},{x.s[0]!r},{x.s[1]!r},{x.a[0]!r},{x.r!r},{int(x.done)}"
                       for x in steps(cont, C_TERMINATED)),
                header=header)

write_minari("continuous_minari.h5", cont, C_TERMINATED, box(2), box(1), lambda s: s[-1:] + 0.5)
write_d4rl("continuous_d4rl.h5", cont, C_TERMINATED, cast=np.float32)
write_imitation("continuous.npz", cont, C_TERMINATED, lambda s: s[-1:] * 2, compressed=False)
write_lines("continuous.jsonl",
            (json.dumps({"episode": x.e, "t": x.t, "state": x.s.tolist(), "action": x.a.tolist(),
                         "reward": float(x.r), "done": x.done})
             for x in steps(cont, C_TERMINATED)))

# ---- broken files.
with open(path("finite_minari.h5"), "rb") as f:
    good = f.read()
with open(path("truncated.h5"), "wb") as f:
    f.write(good[: len(good) // 2])
with open(path("finite.npz"), "rb") as f:
    good_npz = f.read()
with open(path("truncated.npz"), "wb") as f:
    f.write(good_npz[: len(good_npz) * 2 // 3])
with open(path("csv_named.h5"), "w") as f:
    f.write("episode,t,state,action\n0,0,1,1\n")
with open(path("csv_named.npz"), "w") as f:
    f.write("episode,t,state,action\n0,0,1,1\n")
with h5py.File(path("dict_obs.h5"), "w") as h:
    g = h.create_group("episode_0")
    o = g.create_group("observations")
    o.create_dataset("position", data=np.zeros((3, 2)))
    o.create_dataset("velocity", data=np.zeros((3, 2)))
    g.create_dataset("actions", data=np.zeros((2, 1)))
with h5py.File(path("string_actions.h5"), "w") as h:
    g = h.create_group("episode_0")
    g.create_dataset("observations", data=np.array([1, 2, 3]))
    g.create_dataset("actions", data=np.array([b"up", b"down"]))
with h5py.File(path("out_of_range.h5"), "w") as h:
    h.attrs["observation_space"] = discrete(NUM_STATES)
    h.attrs["action_space"] = discrete(NUM_ACTIONS)
    for i in range(2):
        g = h.create_group(f"episode_{i}")
        g.create_dataset("observations", data=np.array([1, 2, 3, 4]))
        g.create_dataset("actions", data=np.array([0, 1, 2]) if i == 0 else np.array([0, 7, 1]))
with h5py.File(path("foreign.h5"), "w") as h:
    h.create_dataset("images", data=np.zeros((2, 2)))
np.savez(path("object_obs.npz"), obs=np.array([{}, {}, {}], dtype=object), acts=np.array([1, 2]),
         terminal=np.array([True]), indices=np.array([], dtype=np.int64))
with open(path("bad.jsonl"), "w") as f:
    f.write('{"episode": 0, "t": 0, "state": 1, "action": 0}\n')
    f.write('{"episode": 0, "t": 1, "state": "x", "action": 0}\n')
print("fixtures written to", OUT)
