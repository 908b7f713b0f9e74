"""navsafe from Python: the in-process vector env in Gymnasium's shape, the
trained policies, and the evaluator's results benchmark for any policy.

    PYTHONPATH=build/python /usr/bin/python3 -c "import navsafe"

    env = navsafe.make_vec(profile="table1", variant="dz", num_envs=64, seed=1)
    obs, infos = env.reset()
    obs, rewards, terminations, truncations, infos = env.step(actions)

    policy = navsafe.Policy.load("policies/table1/dz.ckpt")
    result = navsafe.evaluate(policy, set="paper", episodes=500, seed=1, out_dir="out")

    remote = navsafe.connect(servers=2, domain=7)  # lockstep navsafe-server processes

See docs/python.md.
"""

import json as _json
import os as _os

from . import _navsafe
from ._navsafe import OUTCOMES, Policy
from .spaces import HAVE_GYMNASIUM, Box
from .vector import (
    AUTORESET_MODE,
    RemoteVecEnv,
    VecEnv,
    check_seed,
    config_dir,
    connect,
    env_files,
    make_vec,
)

__all__ = [
    "AUTORESET_MODE",
    "Box",
    "HAVE_GYMNASIUM",
    "OUTCOMES",
    "Policy",
    "RemoteVecEnv",
    "VecEnv",
    "config_dir",
    "connect",
    "evaluate",
    "make_vec",
]

_SETS = ("paper", "hard", "crossing", "encounter", "gap")


def evaluate(
    policy,
    set="paper",
    episodes=500,
    seed=1,
    out_dir=None,
    *,
    profile=None,
    variant="dz",
    overlays=(),
    label=None,
    humans=None,
    num_envs=16,
    scenarios=(),
    records=None,
):
    """The results benchmark of navsafe-bench-policy for any policy.

    Plays SPEC §8's benchmark set (``set``: paper, hard, crossing,
    encounter or gap; or the ``scenarios`` files once each) from the
    evaluation seed stream with base seed ``seed`` and judges every episode
    with the evaluator's metrics. ``policy`` is any callable from a batch of
    observations (float32, shape (n, obs_dim), n ≤ num_envs: the envs still
    playing, in env order) to actions (shape (n, 2): v [m/s], w [rad/s]).

    The env: a :class:`Policy`'s checkpoint's benchmark env, as
    navsafe-bench-policy uses; for any other callable (or to override it)
    ``profile`` ('table1', 'paper' or a file) with ``variant``. ``overlays``
    are laid over it as ``--env-overlay`` does.

    With ``out_dir`` it writes result.json, episodes.csv and table1.md there,
    the same files navsafe-bench-policy writes (byte-identical for the same
    checkpoint, set, episodes and seed). Returns result.json's content as a
    dict; ``result["table1_md"]`` holds the table.

    The label of the table is the variant for a Policy (as the tool's) and
    'python' for other callables, unless ``label`` is given.

    ``records`` records every episode to that file: a ``.mcap`` name writes
    MCAP with ROS 2 messages (opens in Foxglove; docs/recordings.md), any
    other name a .navrec stream, as navsafe-bench-policy --records does.
    """
    if not callable(policy):
        raise TypeError("policy must be callable: a batch of observations to actions")
    if set not in _SETS:
        raise ValueError(f"set must be one of {', '.join(_SETS)}, got {set!r}")
    if isinstance(episodes, bool) or not isinstance(episodes, int):
        raise TypeError(f"episodes must be an int, got {type(episodes).__name__}")
    seed = check_seed(seed)
    files = "" if profile is None else env_files(profile, ())
    if isinstance(overlays, (str, _os.PathLike)):
        overlays = [overlays]
    overlays = [_os.fspath(o) for o in overlays or ()]
    if isinstance(scenarios, (str, _os.PathLike)):
        scenarios = [scenarios]
    scenarios = [_os.fspath(s) for s in scenarios or ()]
    if label is None:
        label = "" if isinstance(policy, Policy) else "python"
    text, table = _navsafe._evaluate(
        policy,
        set,
        int(episodes),
        seed,
        "" if out_dir is None else _os.fspath(out_dir),
        files,
        variant,
        overlays,
        label,
        -1 if humans is None else int(humans),
        int(num_envs),
        scenarios,
        "" if records is None else _os.fspath(records),
    )
    result = _json.loads(text)
    result["table1_md"] = table
    return result
