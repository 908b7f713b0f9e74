# examples/python/ppo_torch.py learns: with a fixed seed, 20 updates of
# 64 envs x 128 steps (164k env steps) on table1 dz. The first updates
# collide in nearly every episode and the near-obstacle penalty dominates;
# by the last updates the policy has learnt to keep off walls and people:
# the mean reward per step and the collision share of finished episodes
# both improve by a wide margin (seen: -0.099 -> -0.037 per step, and
# 99 % -> 50 % collisions).
import importlib.util

import numpy as np
import pytest

torch = pytest.importorskip("torch")


def load_example(source_dir):
    path = source_dir / "examples" / "python" / "ppo_torch.py"
    spec = importlib.util.spec_from_file_location("ppo_torch", path)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def test_ppo_learns_to_stop_colliding(source_dir, tmp_path):
    ppo = load_example(source_dir)
    stats, (net, norm, low, high) = ppo.train(updates=20, seed=1, out=str(tmp_path),
                                               log=lambda s: None)
    assert len(stats) == 20 and stats[-1]["env_steps"] == 20 * 64 * 128
    first = np.mean([s["mean_step_reward"] for s in stats[:3]])
    last = np.mean([s["mean_step_reward"] for s in stats[-5:]])
    assert last > first + 0.02, (first, last)

    def share(ss, key):
        n = sum(s["episodes"] for s in ss)
        return sum(s[key] * s["episodes"] for s in ss if s["episodes"]) / n

    assert share(stats[-5:], "collision") < share(stats[:3], "collision") - 0.2
    assert (tmp_path / "ppo_torch.pt").exists()
    # The trained policy goes through the evaluator like any callable.
    res = ppo.evaluate(net, norm, low, high, episodes=4, seed=1)
    assert res["episodes"] == 4 and res["label"] == "ppo_torch"
