"""The in-process vector env in Gymnasium's ``VectorEnv`` shape.

Autoreset: Gymnasium's **same-step** mode (``AutoresetMode.SAME_STEP``). A
step that ends an env's episode (terminated or truncated) resets that env at
once: the returned observation row is the first one of its next episode, and
the episode's last observation is in ``infos["final_obs"]`` (rows valid where
``infos["_final_obs"]``). The reward, termination and truncation returned are
those of the step that ended the episode. There is no extra reset step.

``infos`` (arrays of ``num_envs``):

==================  ==========================================================
``r_s``             arrival reward (r_s)
``r_c``             collision penalty (r_c)
``r_p``             progress reward (r_p)
``r_sz``            static-zone penalty (r_sz, summed over people; 0 unless sz)
``r_dz``            dynamic-zone penalty (r_dz, summed over people; 0 unless dz)
``r_near_obstacle`` the near-obstacle penalty (table1)
``outcome``         int32: 0 running, 1 success, 2 collision, 3 timeout,
                    4 error (a non-finite state), 5 aborted
                    (``navsafe.OUTCOMES`` names them)
``min_scan_m``      the smallest LiDAR range [m]
``applied_action``  (num_envs, 2) the command applied after clamping
``action_clamped``  the action was outside the box and clamped
``action_rejected`` (never here: non-finite actions raise ValueError)
``valid``           the given action was applied (False: a server's
                    substitute, connect() only)
``final_obs``       (num_envs, obs_dim) the last observation of a finished
                    episode, with the mask ``_final_obs``
``episode``         ``{"r": return, "l": length}`` of finished episodes, with
                    the mask ``_episode``
==================  ==========================================================

``rewards`` is the variant's total (the sum of the terms above that it uses).
``terminations``: success, collision or error; ``truncations``: timeout
(``world.max_steps``), to be bootstrapped from ``final_obs``.

Memory: by default the observations (``obs`` and ``infos["final_obs"]``) are
**read-only zero-copy views** of the C++ env's buffers. A view's *content*
is valid until the next ``step()`` or ``reset()`` of this env, which
overwrites it; its memory stays valid as long as the view lives. Copy what
you keep (``obs.copy()``), or make the env with ``copy=True`` to get fresh
arrays each step. Every other returned array is fresh.

Threading: ``step()`` is one C++ call for the whole batch and releases the
GIL while the envs step. One caller at a time: a second thread calling into a
busy env gets ``RuntimeError``.
"""

import os

import numpy as np

from . import _navsafe
from . import spaces as _spaces
from ._paths import CONFIG_DIR as _BUILD_CONFIG_DIR

try:  # pragma: no cover - gymnasium is not packaged by Debian 12
    import gymnasium as _gym

    _Base = _gym.vector.VectorEnv
    try:
        from gymnasium.vector import AutoresetMode as _AutoresetMode

        _SAME_STEP = _AutoresetMode.SAME_STEP
    except ImportError:  # gymnasium < 1.1
        _SAME_STEP = "same-step"
except ImportError:
    _gym = None
    _Base = object
    _SAME_STEP = "same-step"

AUTORESET_MODE = "same-step"


def config_dir():
    """The configs directory that profile names resolve against
    (``$NAVSAFE_CONFIG_DIR``, else the one this build was made from)."""
    return os.environ.get("NAVSAFE_CONFIG_DIR", _BUILD_CONFIG_DIR)


def resolve_profile(profile):
    """A profile name ('table1', 'paper') or a path to an env config file."""
    if not isinstance(profile, (str, os.PathLike)):
        raise TypeError(f"profile must be a name or a path, got {type(profile).__name__}")
    profile = os.fspath(profile)
    if os.path.sep not in profile and not profile.endswith((".pbtxt", ".txt", ".json")):
        profiles = os.path.join(config_dir(), "profiles")
        path = os.path.join(profiles, profile + ".pbtxt")
        if not os.path.isdir(profiles):
            raise ValueError(f"profile '{profile}': no profiles in {profiles} "
                             "(set NAVSAFE_CONFIG_DIR to navsafe's configs/)")
        if not os.path.exists(path):
            names = sorted(
                f[: -len(".pbtxt")]
                for f in os.listdir(os.path.join(config_dir(), "profiles"))
                if f.endswith(".pbtxt")
            )
            raise ValueError(f"unknown profile '{profile}' (known: {', '.join(names)})")
        return path
    return profile


def env_files(profile, overlays):
    """The comma-separated list the C++ loader takes: the profile, then each
    overlay laid over it (the fields an overlay sets win)."""
    if isinstance(overlays, (str, os.PathLike)):
        overlays = [overlays]
    files = [resolve_profile(profile)]
    for o in overlays or ():
        if not isinstance(o, (str, os.PathLike)):
            raise TypeError(f"overlays must be paths, got {type(o).__name__}")
        o = os.fspath(o)
        if "," in o:
            raise ValueError(f"an overlay path may not contain ',': {o!r}")
        files.append(o)
    if "," in files[0]:
        raise ValueError(f"a profile path may not contain ',': {files[0]!r}")
    return ",".join(files)


def check_seed(seed, what="seed"):
    if isinstance(seed, (bool, np.bool_)) or not isinstance(seed, (int, np.integer)):
        raise TypeError(f"{what} must be an int, got {type(seed).__name__}")
    seed = int(seed)
    if not 0 <= seed < 2**64:
        raise ValueError(f"{what} must be in [0, 2**64), got {seed}")
    return seed


class VecEnv(_Base):
    """``num_envs`` navsafe envs stepped together (see the module's doc)."""

    metadata = {"autoreset_mode": _SAME_STEP, "render_modes": []}
    render_mode = None
    spec = None

    def __init__(
        self,
        profile="table1",
        variant="dz",
        num_envs=16,
        seed=1,
        overlays=(),
        num_humans=None,
        benchmark=None,
        copy=False,
        threads=1,
    ):
        if threads not in (1, 2) or isinstance(threads, bool):
            raise ValueError(f"threads must be 1 or 2, got {threads!r}")
        if isinstance(num_envs, bool) or not isinstance(num_envs, (int, np.integer)):
            raise TypeError(f"num_envs must be an int, got {type(num_envs).__name__}")
        if num_humans is not None and (
            isinstance(num_humans, bool) or not isinstance(num_humans, (int, np.integer))
        ):
            raise TypeError(f"num_humans must be an int, got {type(num_humans).__name__}")
        if not isinstance(variant, str):
            raise TypeError(f"variant must be 'raw', 'sz' or 'dz', got {type(variant).__name__}")
        self._seed = check_seed(seed)
        core = _navsafe._VecEnv(
            env_files(profile, overlays),
            variant,
            int(num_envs),
            self._seed,
            -1 if num_humans is None else int(num_humans),
            benchmark or "",
            bool(copy),
            int(threads),
        )
        self._attach(core, variant)

    def _attach(self, core, variant):
        self._core = core
        self.num_envs = self._core.num_envs
        self.variant = variant
        self.layout = self._core.layout
        obs_lo, obs_hi = self._core.obs_bounds
        act_lo, act_hi = self._core.action_bounds
        self.single_observation_space = _spaces.make_box(obs_lo, obs_hi)
        self.single_action_space = _spaces.make_box(act_lo, act_hi)
        n = self.num_envs
        self.observation_space = _spaces.make_box(
            np.tile(obs_lo, (n, 1)), np.tile(obs_hi, (n, 1))
        )
        self.action_space = _spaces.make_box(np.tile(act_lo, (n, 1)), np.tile(act_hi, (n, 1)))
        self.closed = False
        self._reset_once = False

    @property
    def obs_dim(self):
        return self._core.obs_dim

    @property
    def profile(self):
        return self._core.profile

    @property
    def unwrapped(self):
        return self

    def reset(self, seed=None, options=None):
        """Starts a new episode in every env: ``(obs, infos)``.

        ``seed``: the base seed of the episode streams (episode k of env i
        gets the C++ VecEnv's seed for k·num_envs + i). Without one, the first
        reset uses the constructor's seed and each later one a new seed drawn
        from the previous (reproducible, not the same episodes again).
        ``options``: ``{"num_humans": n}`` sets the people per random episode
        from this reset on (a curriculum); other keys are a ValueError.
        """
        self._check_open()
        num_humans = None
        if options is not None:
            if not isinstance(options, dict):
                raise TypeError(f"options must be a dict, got {type(options).__name__}")
            unknown = set(options) - {"num_humans"}
            if unknown:
                raise ValueError(f"unknown reset options: {sorted(unknown)} (known: num_humans)")
            if "num_humans" in options:
                num_humans = options["num_humans"]
                if isinstance(num_humans, bool) or not isinstance(num_humans, (int, np.integer)):
                    raise TypeError("options['num_humans'] must be an int")
                num_humans = int(num_humans)
        if seed is None and not self._reset_once:
            seed = self._seed
        if seed is not None:
            seed = check_seed(seed)
        obs = self._core.reset(seed, num_humans)
        self._seed = self._core.seed
        self._reset_once = True
        return obs, {}

    def step(self, actions):
        """One control step of every env: ``(obs, rewards, terminations,
        truncations, infos)``. ``actions``: float32/float64 of shape
        (num_envs, 2) — linear [m/s] and angular [rad/s] velocity, clamped to
        the action box (``infos["action_clamped"]``). A wrong shape, a
        non-float dtype or a NaN/inf raises ValueError/TypeError and steps
        nothing."""
        self._check_open()
        return self._core.step(actions)

    def set_num_humans(self, n):
        """People per random episode from each env's next reset on."""
        self._core.set_num_humans(int(n))

    def close(self, **kwargs):
        self.closed = True

    def render(self):
        return None

    def _check_open(self):
        if self.closed:
            raise RuntimeError("the env is closed")

    def __repr__(self):
        return (
            f"navsafe.VecEnv(profile='{self.profile}', variant='{self.variant}', "
            f"num_envs={self.num_envs}, obs_dim={self.obs_dim})"
        )


class RemoteVecEnv(VecEnv):
    """The same env over lockstep navsafe-server processes (see connect())."""

    def __init__(
        self,
        servers=1,
        domain=None,
        partition=None,
        transport=None,
        profile="table1",
        variant="dz",
        num_envs=0,
        seed=1,
        overlays=(),
        shm=True,
        seeding="backend",
        discovery_timeout_s=30.0,
        step_timeout_s=5.0,
    ):
        if not _navsafe.HAVE_DDS:
            raise RuntimeError("this navsafe was built without the DDS service (NAVSAFE_BUILD_DDS)")
        if isinstance(servers, str):
            ids, count = [servers], 1
        elif isinstance(servers, (int, np.integer)) and not isinstance(servers, bool):
            ids, count = [], int(servers)
        elif isinstance(servers, (list, tuple)) and all(isinstance(x, str) for x in servers):
            ids, count = list(servers), len(servers)
        else:
            raise TypeError("servers must be a count, a server id or a list of server ids")
        if isinstance(num_envs, bool) or not isinstance(num_envs, (int, np.integer)):
            raise TypeError(f"num_envs must be an int, got {type(num_envs).__name__}")
        if domain is not None and (isinstance(domain, bool) or not isinstance(domain, (int, np.integer))):
            raise TypeError(f"domain must be an int, got {type(domain).__name__}")
        self._seed = check_seed(seed)
        core = _navsafe._RemoteEnv(
            env_files(profile, overlays),
            variant,
            int(num_envs),
            self._seed,
            ids,
            count,
            "" if domain is None else str(int(domain)),
            partition or "",
            transport or "",
            bool(shm),
            seeding,
            float(discovery_timeout_s),
            float(step_timeout_s),
        )
        self._attach(core, variant)

    @property
    def servers(self):
        """(server id, envs) of each server, in slot order."""
        return self._core.servers

    @property
    def stats(self):
        """The client's counters: steps, server losses, rejoins, invalid transitions..."""
        return self._core.stats

    def close(self, **kwargs):
        if not self.closed:
            self._core.close()
        self.closed = True

    def __repr__(self):
        return (
            f"navsafe.RemoteVecEnv(servers={[s for s, _ in self.servers]}, "
            f"profile='{self.profile}', variant='{self.variant}', num_envs={self.num_envs})"
        )


def connect(
    servers=1,
    domain=None,
    partition=None,
    transport=None,
    *,
    profile="table1",
    variant="dz",
    num_envs=0,
    seed=1,
    overlays=(),
    shm=True,
    seeding="backend",
    discovery_timeout_s=30.0,
    step_timeout_s=5.0,
):
    """The vector env over lockstep navsafe-server processes, through the
    client library (agent::DdsBackend): the same reset()/step() and infos as
    make_vec().

    servers: how many servers to find on the domain and partition, or their
        ids (a str or a list). Each server's envs become consecutive slots.
    domain, partition, transport ('shm_udp', 'udp', 'loopback',
        'discovery'): None takes NAVSAFE_DOMAIN_ID / NAVSAFE_PARTITION /
        NAVSAFE_TRANSPORT, else navsafe's defaults.
    profile, variant, overlays: the env the servers must run (checked at
        connect: the servers' env fingerprint, the differing fields named;
        start the servers with `navsafe-agent env-config`'s file).
    num_envs: 0 = every env of the servers; else that many, spread evenly.
    seed, seeding: 'backend' (default) seeds every episode from `seed` as
        make_vec(seed=seed, num_envs=N) does, whatever the servers;
        'server' keeps the servers' own streams. A connected env's seed is
        fixed: reset(seed=...) accepts only that seed.
    shm: use a server's shared-memory lockstep channel when it offers one on
        this host.
    Observations are fresh arrays (copies of what the DDS samples carried);
    ``infos["valid"]`` is False where the server applied something other
    than the given action (a late step). close() releases the servers' envs.
    """
    return RemoteVecEnv(
        servers=servers,
        domain=domain,
        partition=partition,
        transport=transport,
        profile=profile,
        variant=variant,
        num_envs=num_envs,
        seed=seed,
        overlays=overlays,
        shm=shm,
        seeding=seeding,
        discovery_timeout_s=discovery_timeout_s,
        step_timeout_s=step_timeout_s,
    )


def make_vec(
    profile="table1",
    variant="dz",
    num_envs=16,
    seed=1,
    overlays=(),
    num_humans=None,
    benchmark=None,
    copy=False,
    threads=1,
):
    """A :class:`VecEnv` of ``num_envs`` in-process navsafe envs.

    profile: 'table1' or 'paper' (configs/profiles/), or a path to an env
        config (.pbtxt or .json).
    variant: 'raw', 'sz' or 'dz': the reward and the observation's zone
        model (as navsafe-agent train --variant).
    overlays: env config files laid over the profile in order (obstacles,
        sensor noise, a map...).
    num_humans: people per random episode (None: the profile's).
    benchmark: None (the training generator, training seed stream), or
        'paper' / 'hard' / 'crossing': SPEC §8's benchmark episodes from the
        evaluation seed stream with the evaluation goal radius.
    copy: return fresh observation arrays instead of zero-copy views.
    threads: 2 steps each batch in two halves on two threads (the GIL is
        released meanwhile); the episodes are the same as with 1.
    """
    return VecEnv(
        profile=profile,
        variant=variant,
        num_envs=num_envs,
        seed=seed,
        overlays=overlays,
        num_humans=num_humans,
        benchmark=benchmark,
        copy=copy,
        threads=threads,
    )
