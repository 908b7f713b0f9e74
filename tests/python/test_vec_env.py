# navsafe.make_vec: the in-process vector env in Gymnasium's VectorEnv shape
# (shapes, spaces, same-step autoreset, reward terms, determinism, zero-copy
# views) and its clear errors for bad input.
import math
import pathlib

import numpy as np
import pytest

import navsafe

N = 8


@pytest.fixture
def env():
    return navsafe.make_vec(profile="table1", variant="dz", num_envs=N, seed=5)


def random_actions(env, rng):
    lo, hi = env.single_action_space.low, env.single_action_space.high
    return rng.uniform(lo, hi, size=(env.num_envs, 2)).astype(np.float32)


def test_package_is_the_built_one():
    pkg = pathlib.Path(navsafe.__file__).parent
    assert pkg.parent.name == "python"
    assert list(pkg.glob("_navsafe*.so")), "the extension sits in the package dir"
    assert navsafe.AUTORESET_MODE == "same-step"


def test_reset_shapes_and_spaces(env):
    obs, infos = env.reset()
    lay = env.layout
    assert lay["size"] == 360 + 21 * 12 + 21 + 10 == env.obs_dim
    assert obs.shape == (N, env.obs_dim) and obs.dtype == np.float32
    assert isinstance(infos, dict)
    assert env.single_observation_space.shape == (env.obs_dim,)
    assert env.observation_space.shape == (N, env.obs_dim)
    assert env.single_action_space.shape == (2,)
    assert env.action_space.shape == (N, 2)
    np.testing.assert_allclose(env.single_action_space.low, [0.0, -math.pi / 6], rtol=1e-6)
    np.testing.assert_allclose(env.single_action_space.high, [1.2, math.pi / 6], rtol=1e-6)
    # Every observation row lies in the observation space (scan in [0, 8]).
    for row in obs:
        assert env.single_observation_space.contains(row)
    assert obs[:, :360].max() <= 8.0 and obs[:, :360].min() >= 0.0
    a = env.action_space.sample()
    assert a.shape == (N, 2) and env.action_space.contains(a)
    if not navsafe.HAVE_GYMNASIUM:
        assert isinstance(env.single_action_space, navsafe.Box)


def test_step_same_step_autoreset_and_reward_terms(env):
    rng = np.random.default_rng(0)
    obs, _ = env.reset(seed=11)
    t_col = env.layout["robot_offset"] + 9  # t = step / max_steps
    returns = np.zeros(N)
    lengths = np.zeros(N, dtype=int)
    ended = 0
    for _ in range(600):  # > max_steps (512): every env ends at least once
        obs, rew, term, trunc, info = env.step(random_actions(env, rng))
        assert rew.shape == (N,) and rew.dtype == np.float64
        assert term.dtype == np.bool_ and trunc.dtype == np.bool_
        assert not np.any(term & trunc)
        assert info["valid"].all()
        terms = info["r_s"] + info["r_c"] + info["r_p"] + info["r_sz"] + info["r_dz"]
        np.testing.assert_allclose(rew, terms + info["r_near_obstacle"], atol=1e-12)
        assert np.all(info["r_sz"] == 0.0)  # the dz variant: no static-zone term
        returns += rew
        lengths += 1
        done = term | trunc
        np.testing.assert_array_equal(info["_final_obs"], done)
        np.testing.assert_array_equal(info["_episode"], done)
        for i in np.flatnonzero(done):
            ended += 1
            # Same-step autoreset: obs is the next episode's first, the
            # final one is in infos.
            assert obs[i, t_col] == 0.0
            assert info["final_obs"][i, t_col] > 0.0
            if trunc[i]:
                assert info["final_obs"][i, t_col] == pytest.approx(1.0)
                assert navsafe.OUTCOMES[info["outcome"][i]] == "timeout"
            else:
                assert navsafe.OUTCOMES[info["outcome"][i]] in ("success", "collision", "error")
            assert info["episode"]["r"][i] == pytest.approx(returns[i], abs=1e-9)
            assert info["episode"]["l"][i] == lengths[i]
            returns[i] = 0.0
            lengths[i] = 0
        assert np.all(info["outcome"][~done] == 0)
    assert ended >= N


def test_dz_has_zone_penalties_and_sz_static_ones():
    for variant, key, other in (("dz", "r_dz", "r_sz"), ("sz", "r_sz", "r_dz")):
        env = navsafe.make_vec(variant=variant, num_envs=16, seed=2, num_humans=15)
        env.reset()
        seen = 0.0
        # Standing still among 15 walkers: someone enters the zone.
        for _ in range(300):
            _, _, _, _, info = env.step(np.zeros((16, 2)))
            seen += np.abs(info[key]).sum()
            assert np.all(info[other] == 0.0)
        assert seen > 0.0, variant


def test_same_seed_same_episodes_other_seed_others():
    a = navsafe.make_vec(num_envs=4, seed=3)
    b = navsafe.make_vec(num_envs=4, seed=3)
    c = navsafe.make_vec(num_envs=4, seed=4)
    oa = a.reset()[0].copy()  # views: the steps below overwrite them
    ob, _ = b.reset()
    oc, _ = c.reset()
    np.testing.assert_array_equal(oa, ob)
    assert not np.array_equal(oa, oc)
    act = np.tile([0.8, 0.1], (4, 1))
    for _ in range(50):
        ra = a.step(act)
        rb = b.step(act)
        np.testing.assert_array_equal(ra[0], rb[0])
        np.testing.assert_array_equal(ra[1], rb[1])
    # reset(seed=s) replays; reset() without a seed moves on.
    o1, _ = a.reset(seed=3)
    np.testing.assert_array_equal(o1, oa)
    o2, _ = a.reset()
    assert not np.array_equal(o2, oa)


def test_observations_are_read_only_views_valid_until_the_next_step(env):
    obs, _ = env.reset()
    assert not obs.flags.writeable and not obs.flags.owndata
    with pytest.raises(ValueError):
        obs[0, 0] = 1.0
    kept = obs.copy()
    act = np.tile([1.0, 0.0], (N, 1))
    obs2, *_ = env.step(act)
    # The view shows the env's buffer: the next step overwrote it.
    np.testing.assert_array_equal(obs, obs2)
    assert not np.array_equal(kept, obs2)
    # A view outlives a re-seeding reset and the env itself (its memory is kept).
    env.reset(seed=99)
    del env
    assert np.isfinite(obs2).all()


def test_copy_true_gives_fresh_arrays():
    env = navsafe.make_vec(num_envs=2, seed=1, copy=True)
    obs, _ = env.reset()
    assert obs.flags.writeable and obs.flags.owndata
    first = obs.copy()
    env.step(np.tile([1.0, 0.0], (2, 1)))
    np.testing.assert_array_equal(obs, first)


def test_float32_and_float64_and_lists_give_the_same_step():
    a = navsafe.make_vec(num_envs=2, seed=8)
    b = navsafe.make_vec(num_envs=2, seed=8)
    c = navsafe.make_vec(num_envs=2, seed=8)
    for e in (a, b, c):
        e.reset()
    act = [[0.5, 0.25], [1.0, -0.5]]  # exact in float32
    ra = a.step(np.array(act, dtype=np.float32))
    rb = b.step(np.array(act, dtype=np.float64))
    rc = c.step(act)
    np.testing.assert_array_equal(ra[0], rb[0])
    np.testing.assert_array_equal(ra[0], rc[0])


def test_non_contiguous_actions_are_read_as_their_values():
    a = navsafe.make_vec(num_envs=3, seed=8)
    b = navsafe.make_vec(num_envs=3, seed=8)
    a.reset()
    b.reset()
    act = np.array([[0.5, 0.25], [1.0, -0.5], [0.1, 0.0]])
    ra = a.step(act)
    fortran = np.asfortranarray(act)
    assert not fortran.flags.c_contiguous
    rb = b.step(fortran)
    np.testing.assert_array_equal(ra[0], rb[0])
    wide = np.zeros((3, 4))
    wide[:, ::2] = act
    rb = b.step(wide[:, ::2])  # strided view
    ra = a.step(act)
    np.testing.assert_array_equal(ra[0], rb[0])


def test_out_of_box_actions_are_clamped_and_flagged(env):
    env.reset()
    act = np.tile([5.0, 0.0], (N, 1))
    *_, info = env.step(act)
    assert info["action_clamped"].all()
    np.testing.assert_allclose(info["applied_action"][:, 0], 1.2)


@pytest.mark.parametrize(
    "bad, exc, words",
    [
        (np.zeros((N, 3)), ValueError, "shape (8, 2)"),
        (np.zeros((N - 1, 2)), ValueError, "shape (8, 2)"),
        (np.zeros(2 * N), ValueError, "shape"),
        (np.zeros((N, 2), dtype=np.int64), TypeError, "float32 or float64"),
        (np.zeros((N, 2), dtype=np.float16), TypeError, "float32 or float64"),
        (np.zeros((N, 2), dtype=bool), TypeError, "float32 or float64"),
        ([["a", "b"]] * N, TypeError, "float32 or float64"),
        (None, TypeError, "float"),
        (np.full((N, 2), np.nan), ValueError, "finite"),
        (np.array([[0.1, 0.0]] * (N - 1) + [[0.1, np.inf]]), ValueError, "actions[7, 1]"),
    ],
)
def test_bad_actions_raise_and_step_nothing(env, bad, exc, words):
    obs, _ = env.reset()
    before = obs.copy()
    with pytest.raises(exc) as e:
        env.step(bad)
    assert words in str(e.value)
    np.testing.assert_array_equal(obs, before)  # nothing stepped
    out = env.step(np.zeros((N, 2), dtype=np.float32))  # and the env still works
    assert out[0].shape == (N, env.obs_dim)


def test_bad_construction_and_use_raise_clear_errors(tmp_path):
    with pytest.raises(ValueError, match="unknown profile 'nope'"):
        navsafe.make_vec(profile="nope")
    with pytest.raises(ValueError, match="variant"):
        navsafe.make_vec(variant="xz")
    with pytest.raises(OSError):
        navsafe.make_vec(overlays=[str(tmp_path / "missing.pbtxt")])
    bad = tmp_path / "bad.pbtxt"
    bad.write_text("world { dt_s: -1 }")
    with pytest.raises(ValueError, match="dt_s"):
        navsafe.make_vec(overlays=[bad])
    garbage = tmp_path / "garbage.pbtxt"
    garbage.write_text("world { this is not text format")
    with pytest.raises((ValueError, OSError)):
        navsafe.make_vec(overlays=[garbage])
    with pytest.raises(ValueError, match="num_envs"):
        navsafe.make_vec(num_envs=0)
    with pytest.raises(TypeError, match="num_envs"):
        navsafe.make_vec(num_envs=2.5)
    with pytest.raises(ValueError, match="seed"):
        navsafe.make_vec(seed=-1)
    with pytest.raises(ValueError, match="benchmark"):
        navsafe.make_vec(benchmark="easy")
    env = navsafe.make_vec(num_envs=2)
    with pytest.raises(RuntimeError, match="reset"):
        env.step(np.zeros((2, 2)))
    with pytest.raises(ValueError, match="unknown reset options"):
        env.reset(options={"humans": 3})
    with pytest.raises(ValueError, match="num_humans"):
        env.reset(options={"num_humans": -2})
    env.close()
    with pytest.raises(RuntimeError, match="closed"):
        env.reset()


def test_overlay_changes_the_world(tmp_path):
    clutter = tmp_path / "clutter.pbtxt"
    clutter.write_text(
        "world { num_static_obstacles: 12 obstacle_min_size_m: 1 obstacle_max_size_m: 4 }"
    )
    plain, _ = navsafe.make_vec(num_envs=32, seed=1, num_humans=0).reset()
    busy, _ = navsafe.make_vec(num_envs=32, seed=1, num_humans=0, overlays=[clutter]).reset()
    # No people: the beams see walls only, or the obstacles too.
    assert np.mean(busy[:, :360] < 8.0) > np.mean(plain[:, :360] < 8.0) + 0.05


def test_num_humans_option_and_benchmark_set():
    env = navsafe.make_vec(num_envs=4, seed=1)
    lay = env.layout
    mask = slice(lay["mask_offset"], lay["mask_offset"] + lay["max_humans"])
    obs, _ = env.reset(options={"num_humans": 0})
    assert obs[:, mask].sum() == 0
    obs, _ = env.reset(options={"num_humans": 12})
    assert obs[:, mask].sum() > 0
    bench = navsafe.make_vec(num_envs=4, seed=1, benchmark="paper")
    obs, _ = bench.reset()
    assert obs.shape == (4, lay["size"])


def test_step_releases_the_gil_and_guards_concurrent_use():
    # While one thread is inside step() (the GIL released), another thread
    # calling the same env is refused with a clear error instead of racing.
    # Were the GIL held for the whole step, the second thread could never
    # get in while the first is stepping, and no call would be refused.
    import threading

    env = navsafe.make_vec(num_envs=256, seed=1)
    env.reset()
    act = np.zeros((256, 2))
    stop = threading.Event()

    def stepper():
        while not stop.is_set():
            env.step(act)

    t = threading.Thread(target=stepper)
    t.start()
    refused = 0
    try:
        for _ in range(200):
            try:
                env.step(act)
            except RuntimeError as e:
                assert "another thread" in str(e)
                refused += 1
                if refused >= 3:
                    break
    finally:
        stop.set()
        t.join()
    assert refused >= 3


def test_two_threads_give_the_same_episodes():
    one = navsafe.make_vec(num_envs=16, seed=6)
    two = navsafe.make_vec(num_envs=16, seed=6, threads=2)
    o1, _ = one.reset()
    o2, _ = two.reset()
    np.testing.assert_array_equal(o1, o2)
    rng = np.random.default_rng(1)
    ended = 0
    for _ in range(300):
        act = rng.uniform(one.single_action_space.low, one.single_action_space.high, (16, 2))
        r1, r2 = one.step(act), two.step(act)
        for k in range(4):
            np.testing.assert_array_equal(r1[k], r2[k])
        np.testing.assert_array_equal(r1[4]["episode"]["r"], r2[4]["episode"]["r"])
        ended += int((r1[2] | r1[3]).sum())
    assert ended > 0
    with pytest.raises(ValueError, match="threads"):
        navsafe.make_vec(threads=3)
