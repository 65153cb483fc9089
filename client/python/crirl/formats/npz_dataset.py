"""imitation's saved trajectories in a .npz archive
(core/formats/npz_dataset.cc)."""
from __future__ import annotations

import numpy as np

from crirl.formats.dataset import Dataset, FormatError, _fmt_double, _Options
from crirl.formats.episode_arrays import _build_dataset, _integral, _Raw, _Space


def _read_npz(path, fmt, options: _Options) -> Dataset:
    import zipfile
    if not zipfile.is_zipfile(path):
        raise FormatError(f"{path}: not a readable .npz (zip) archive: Not a zip archive")
    try:
        z = np.load(path, allow_pickle=False)
    except (zipfile.BadZipFile, ValueError, OSError) as e:
        raise FormatError(f"{path}: not a readable .npz (zip) archive: {e}") from None
    if not hasattr(z, "files"):
        raise FormatError(f"{path}: not a readable .npz (zip) archive: a single .npy array")
    with z:
        arrays = {}
        for key in ("obs", "acts", "indices", "terminal", "rews"):
            if key in z.files:
                try:
                    arrays[key] = z[key]
                except ValueError as e:  # object arrays need pickle
                    raise FormatError(f"{path}:{key}.npy: {e}") from None
        for key in ("obs", "acts", "indices", "terminal"):
            if key not in arrays:
                raise FormatError(f"{path}: missing {key}.npy; imitation's layout has obs, acts, infos, terminal, "
                                  f"rews, indices (the archive holds [{', '.join(k + '.npy' for k in z.files)}])")
    obs, acts, indices, terminal = arrays["obs"], arrays["acts"], arrays["indices"], arrays["terminal"]
    rews = arrays.get("rews")
    num_traj = indices.shape[0] + 1
    if terminal.shape[0] != num_traj:
        raise FormatError(f"{path}:terminal.npy: {terminal.shape[0]} entries for {num_traj} trajectories "
                          f"(indices.npy has {indices.shape[0]})")
    if obs.shape[0] != acts.shape[0] + num_traj:
        raise FormatError(f"{path}:obs.npy: {obs.shape[0]} rows; {num_traj} trajectories of {acts.shape[0]} actions "
                          f"need {acts.shape[0] + num_traj} (one final observation each)")
    if rews is not None and rews.shape[0] != acts.shape[0]:
        raise FormatError(f"{path}:rews.npy: {rews.shape[0]} rewards for {acts.shape[0]} actions")
    episodes, begin = [], 0
    for i in range(num_traj):
        end = acts.shape[0]
        if i + 1 < num_traj:
            v = float(indices.reshape(-1)[i])
            if not _integral(indices) or v < begin or v > acts.shape[0]:
                raise FormatError(f"{path}:indices.npy[{i}]: {_fmt_double(v)} is not a split point in "
                                  f"[{begin}, {acts.shape[0]}]")
            end = int(v)
        episodes.append(_Raw(f"{path}:trajectory {i}", obs[begin + i:end + i + 1], acts[begin:end],
                             None if rews is None else rews[begin:end], bool(terminal.reshape(-1)[i] != 0),
                             path + ":obs.npy", path + ":acts.npy", path + ":rews.npy", begin + i, begin, begin))
        begin = end
    return _build_dataset(episodes, _Space(), _Space(), options, path)
