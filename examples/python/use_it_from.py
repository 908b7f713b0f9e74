# navsafe from Python (docs/use-it-from.md): 16 envs in Gymnasium's VectorEnv
# shape, a policy written in Python judged by navsafe's evaluator, and the
# shipped dz policy's episodes recorded as MCAP for Foxglove.
#   PYTHONPATH=build/python /usr/bin/python3 examples/python/use_it_from.py [OUT_DIR]
# (from the repository root; run by tests/python/test_use_it_from.py)
import sys

import numpy as np

import navsafe

out = sys.argv[1] if len(sys.argv) > 1 else "out/use_it_from"

# Step 16 envs with random actions: (obs, rewards, terminations, truncations, infos).
env = navsafe.make_vec(profile="table1", variant="dz", num_envs=16, seed=1)
obs, infos = env.reset(seed=1)
for _ in range(50):
    obs, rewards, terminations, truncations, infos = env.step(env.action_space.sample())
print("observations", obs.shape, "mean reward", float(np.mean(rewards)))


# Any callable from a batch of observations to actions (v [m/s], w [rad/s]) is a policy.
def cautious(observations):
    return np.tile(np.array([0.3, 0.0], dtype=np.float32), (len(observations), 1))


result = navsafe.evaluate(cautious, set="paper", episodes=4, seed=1, profile="table1",
                          out_dir=out + "/cautious")
print("cautious: success", result["success_rate"]["value"])

# The shipped dz policy on the same episodes, recorded: open dz.mcap in Foxglove.
policy = navsafe.Policy.load("policies/table1/dz.ckpt")
result = navsafe.evaluate(policy, set="paper", episodes=4, seed=1, out_dir=out + "/dz",
                          records=out + "/dz.mcap")
print("dz: success", result["success_rate"]["value"], "records", out + "/dz.mcap")
