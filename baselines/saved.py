"""A saved stable-baselines3 model as a picklable predictor (loaded lazily in each process)."""

from __future__ import annotations

import io
from pathlib import Path

import numpy as np

__all__ = ["SavedModelPolicy"]

_FAMILY_BY_DIM = {2: "sta", 1: "fosmc", 4: "hybrid"}


def infer_family(action_space, observation_space=None) -> tuple[str | None, str | None]:
    """``(controller, observation)`` of ``Chattering-v0`` spaces (None where they do not tell)."""
    shape = getattr(action_space, "shape", None)
    controller = _FAMILY_BY_DIM.get(int(shape[0])) if shape and len(shape) == 1 else None
    observation = None
    oshape = getattr(observation_space, "shape", None)
    if oshape and len(oshape) == 1:
        from chatter_gym.envs import EnvConfig

        # a "full" observation without or with the env's critic_phase pair ("measured" has more entries)
        full = {EnvConfig(critic_phase=c).obs_dim for c in (False, True)}
        observation = "full" if oshape[0] in full else "measured"
    return controller, observation


class SavedModelPolicy:
    """An SB3 model saved with ``model.save(path)``, loaded on first ``predict`` in each process.

    Pickling drops the loaded model; the saved file's bytes travel instead (a few hundred kB), so
    the policy can be sent to the worker processes or Ray workers of ``evaluate_policies`` (which
    need not see the driver's disk); this is how to evaluate a trained agent in parallel
    (``evaluate_policies({"ppo": "runs/ppo.zip"})`` wraps a path in this class).

    Parameters
    ----------
    path : str or Path
        The ``.zip`` written by SB3.
    algo : str, default "PPO"
        Name of the SB3 algorithm class that loads it.
    controller, observation : str, optional
        Env family and observation mode; inferred from the model's spaces when not given.
    name : str, optional
        Defaults to the file stem.
    """

    def __init__(self, path, algo: str = "PPO", controller: str | None = None, observation: str | None = None,
                 name: str | None = None):
        self.path = Path(path)
        if not self.path.exists() and not self.path.with_suffix(".zip").exists():
            raise ValueError(f"path: no saved model at {str(path)!r}")
        self.algo = str(algo)
        self.name = name or self.path.stem
        self._model = None
        self._data: bytes | None = None  # the file's contents, once pickled (see __getstate__)
        self._controller, self._observation = controller, observation

    def _load(self):
        if self._model is None:
            import stable_baselines3

            cls = getattr(stable_baselines3, self.algo, None)
            if cls is None:
                raise ValueError(f"algo: stable_baselines3 has no algorithm {self.algo!r}")
            src = io.BytesIO(self._data) if self._data is not None else str(self.path)
            self._model = cls.load(src, device="cpu")
        return self._model

    @property
    def controller(self) -> str:
        if self._controller is None:
            m = self._load()
            self._controller = infer_family(m.action_space)[0] or "sta"
        return self._controller

    @property
    def observation(self) -> str:
        if self._observation is None:
            m = self._load()
            self._observation = infer_family(m.action_space, m.observation_space)[1] or "full"
        return self._observation

    def predict(self, observation, state=None, episode_start=None, deterministic: bool = True):
        act, state = self._load().predict(np.asarray(observation, dtype=np.float32), state=state,
                                          episode_start=episode_start, deterministic=deterministic)
        return act, state

    def __getstate__(self):
        d = dict(self.__dict__)
        d["_model"] = None
        if d.get("_data") is None:
            path = self.path if self.path.exists() else self.path.with_suffix(".zip")
            d["_data"] = path.read_bytes()
        return d

    def __repr__(self) -> str:
        return f"SavedModelPolicy({str(self.path)!r}, algo={self.algo!r})"
