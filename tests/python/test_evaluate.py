# navsafe.Policy and navsafe.evaluate: a checkpoint's policy from Python,
# judged by the evaluator through any callable, byte-identical to
# navsafe-bench-policy on the same seeds; and the clear errors of bad input.
import json
import subprocess

import numpy as np
import pytest

import navsafe

CKPT = "policies/table1/{}.ckpt"


def bench_policy(binary_dir, out, *args):
    cmd = [str(binary_dir / "tools" / "navsafe-bench-policy"), *args, "--out-dir", str(out)]
    r = subprocess.run(cmd, capture_output=True, text=True, timeout=240)
    assert r.returncode == 0, r.stderr


def same_files(a, b):
    for name in ("result.json", "episodes.csv", "table1.md"):
        assert (a / name).read_bytes() == (b / name).read_bytes(), name


@pytest.mark.parametrize(
    "variant, set_, episodes, seed",
    [("dz", "paper", 20, 1), ("dz", "paper", 20, 7), ("sz", "encounter", 9, 2)],
)
def test_policy_through_evaluate_is_byte_identical_to_bench_policy(
    tmp_path, binary_dir, variant, set_, episodes, seed
):
    ckpt = CKPT.format(variant)
    bench_policy(
        binary_dir,
        tmp_path / "cli",
        "--checkpoint", ckpt, "--set", set_, "--episodes", str(episodes), "--seed", str(seed),
    )
    policy = navsafe.Policy.load(ckpt)
    res = navsafe.evaluate(policy, set=set_, episodes=episodes, seed=seed, out_dir=tmp_path / "py")
    same_files(tmp_path / "cli", tmp_path / "py")
    assert res["episodes"] == episodes
    assert res["variant"] == variant
    assert res["table1_md"] == (tmp_path / "py" / "table1.md").read_text()
    on_disk = json.loads((tmp_path / "py" / "result.json").read_text())
    assert on_disk["counts"] == res["counts"]


def test_overlays_are_bench_policys_env_overlay(tmp_path, binary_dir):
    clutter = tmp_path / "clutter.pbtxt"
    clutter.write_text(
        "world { num_static_obstacles: 12 obstacle_min_size_m: 1 obstacle_max_size_m: 4 }"
    )
    ckpt = CKPT.format("dz")
    bench_policy(binary_dir, tmp_path / "cli", "--checkpoint", ckpt, "--episodes", "12",
                 "--env-overlay", str(clutter))
    policy = navsafe.Policy.load(ckpt)
    navsafe.evaluate(policy, episodes=12, overlays=[clutter], out_dir=tmp_path / "py")
    same_files(tmp_path / "cli", tmp_path / "py")
    navsafe.evaluate(policy, episodes=12, out_dir=tmp_path / "plain")
    assert (tmp_path / "plain" / "episodes.csv").read_bytes() != (
        tmp_path / "py" / "episodes.csv"
    ).read_bytes()


def test_any_callable_gives_the_same_as_the_policy(tmp_path):
    policy = navsafe.Policy.load(CKPT.format("dz"))
    calls = []

    def wrapped(obs):
        assert obs.dtype == np.float32 and obs.shape[1] == policy.obs_dim
        assert 1 <= obs.shape[0] <= 16
        calls.append(obs.shape[0])
        return policy(obs).tolist()  # a list: converted

    navsafe.evaluate(policy, episodes=12, seed=4, out_dir=tmp_path / "a")
    navsafe.evaluate(wrapped, episodes=12, seed=4, out_dir=tmp_path / "b", profile="table1",
                     label="dz")
    # The callable ran in the checkpoint's env (the profile it was trained
    # on, benchmark arena), batches of the envs still playing.
    same_files(tmp_path / "a", tmp_path / "b")
    assert calls[0] == 12 and calls[-1] < 12


def test_policy_call_is_deterministic_and_in_the_box():
    policy = navsafe.Policy.load(CKPT.format("dz"))
    assert policy.variant == "dz"
    env = navsafe.make_vec(num_envs=6, seed=3)
    obs, _ = env.reset()
    a = policy(obs)
    b = policy(np.array(obs))
    assert a.shape == (6, 2) and a.dtype == np.float64
    np.testing.assert_array_equal(a, b)
    lo, hi = policy.action_low, policy.action_high
    assert np.all(a[:, 0] >= lo[0]) and np.all(a[:, 0] <= hi[0])
    assert np.all(a[:, 1] >= lo[1]) and np.all(a[:, 1] <= hi[1])
    one = policy(obs[2])
    assert one.shape == (2,)
    np.testing.assert_array_equal(one, a[2])
    assert policy(np.zeros((0, policy.obs_dim), np.float32)).shape == (0, 2)
    # The policy drives: one episode with it gets somewhere.
    d0 = obs[:, env.layout["robot_offset"]].copy()
    for _ in range(30):
        obs, *_ = env.step(policy(obs))
    assert np.mean(obs[:, env.layout["robot_offset"]]) < np.mean(d0)


def test_policy_bad_input(tmp_path):
    policy = navsafe.Policy.load(CKPT.format("dz"))
    d = policy.obs_dim
    with pytest.raises(ValueError, match="shape"):
        policy(np.zeros((3, d + 1), np.float32))
    with pytest.raises(TypeError, match="float32 or float64"):
        policy(np.zeros((3, d), np.int32))
    x = np.zeros((3, d), np.float32)
    x[1, 5] = np.nan
    with pytest.raises(ValueError, match=r"observations\[1, 5\]"):
        policy(x)
    with pytest.raises(OSError):
        navsafe.Policy.load(str(tmp_path / "missing.ckpt"))
    junk = tmp_path / "junk.ckpt"
    junk.write_bytes(b"NSAGCKP1" + b"\x00" * 40)
    with pytest.raises((OSError, ValueError)):
        navsafe.Policy.load(str(junk))
    with pytest.raises(ValueError, match="mean"):
        navsafe.Policy.load(CKPT.format("dz"), action="median")


def test_a_python_planner_is_judged(tmp_path):
    # Head for the goal: v ∝ distance · cos(bearing), w ∝ bearing (robot block, docs/observation.md).
    env = navsafe.make_vec(num_envs=1)
    r = env.layout["robot_offset"]

    def to_goal(obs):
        v = np.clip(obs[:, r] * 0.5, 0.0, 1.2) * np.maximum(obs[:, r + 7], 0.0)
        w = np.clip(obs[:, r + 6], -0.5, 0.5)
        return np.stack([v, w], axis=1)

    res = navsafe.evaluate(to_goal, episodes=10, seed=1, profile="table1", variant="raw",
                           humans=0, out_dir=tmp_path)
    assert res["label"] == "python" and res["variant"] == "raw"
    assert res["episodes"] == 10
    # An empty arena: heading straight for the goal succeeds.
    assert res["counts"]["success"] == 10
    lines = (tmp_path / "episodes.csv").read_text().splitlines()
    assert len(lines) == 11


def test_evaluate_bad_input_and_policy_errors():
    policy = navsafe.Policy.load(CKPT.format("dz"))
    with pytest.raises(TypeError, match="callable"):
        navsafe.evaluate(42)
    with pytest.raises(ValueError, match="set"):
        navsafe.evaluate(policy, set="easy")
    with pytest.raises(ValueError, match="profile"):
        navsafe.evaluate(lambda o: np.zeros((len(o), 2)), episodes=2)
    with pytest.raises(ValueError, match="humans"):
        navsafe.evaluate(policy, set="encounter", humans=3, episodes=3)

    def boom(obs):
        raise ZeroDivisionError("planner failed")

    with pytest.raises(ZeroDivisionError, match="planner failed"):
        navsafe.evaluate(boom, episodes=2, profile="table1")
    with pytest.raises(ValueError, match=r"shape \(2, 2\)"):
        navsafe.evaluate(lambda o: np.zeros((len(o), 3)), episodes=2, profile="table1")
    with pytest.raises(ValueError, match="finite"):
        navsafe.evaluate(lambda o: np.full((len(o), 2), np.nan), episodes=2, profile="table1")
    with pytest.raises(TypeError, match="float32 or float64"):
        navsafe.evaluate(lambda o: "go", episodes=2, profile="table1")
    # The policy still works after all that.
    res = navsafe.evaluate(policy, episodes=2, seed=1)
    assert res["episodes"] == 2
