# navsafe.connect: the vector env over a real lockstep navsafe-server process
# on loopback (its own DDS domain and partition, bounded waits, stopped at
# the end). With backend seeding its episodes are make_vec's with the same
# profile, variant, overlays, seed and env count: the same observations,
# rewards and ends, step by step.
import os
import random
import signal
import subprocess

import numpy as np
import pytest

import navsafe

pytestmark = pytest.mark.skipif(not navsafe._navsafe.HAVE_DDS, reason="built without DDS")


@pytest.fixture
def dds(tmp_path, binary_dir):
    """A private domain + partition, the env files, and a server starter."""
    domain = 1 + (os.getpid() * 7 + random.randrange(3)) % 200
    partition = f"test-py-connect-{os.getpid()}-{random.randrange(100000)}"
    overlay = tmp_path / "short.pbtxt"
    overlay.write_text("world { max_steps: 60 }")  # timeouts within the test
    env_cfg = tmp_path / "env.pbtxt"
    r = subprocess.run(
        [str(binary_dir / "agent" / "navsafe-agent"), "env-config", "--env",
         f"configs/profiles/table1.pbtxt,{overlay}", "--variant", "dz", "--out", str(env_cfg)],
        capture_output=True, text=True, timeout=60)
    assert r.returncode == 0, r.stderr
    procs = []

    def start(name, num_envs, base_seed=1):
        cfg = tmp_path / f"{name}.pbtxt"
        cfg.write_text(
            f'env_config: "{env_cfg}"\nnum_envs: {num_envs}\nmode: MODE_LOCKSTEP\n'
            f"threads: 1\nauto_reset: true\nbase_seed: {base_seed}\nworld_state_every: 0\n"
            "status_period_s: 0.2\nid_check_s: 0.5\n"
            f'dds {{ domain_id: {domain} partition: "{partition}" transport: TRANSPORT_LOOPBACK }}\n'
        )
        env = dict(os.environ, NAVSAFE_DOMAIN_ID=str(domain), NAVSAFE_PARTITION=partition,
                   NAVSAFE_TRANSPORT="loopback", NAVSAFE_SERVER_ID="")
        log = open(tmp_path / f"{name}.log", "w")
        p = subprocess.Popen([str(binary_dir / "server" / "navsafe-server"), "--config", str(cfg)],
                             env=env, stdout=log, stderr=subprocess.STDOUT)
        procs.append((p, log))
        return p

    yield {"domain": domain, "partition": partition, "overlay": overlay, "start": start,
           "dir": tmp_path}
    for p, log in procs:
        if p.poll() is None:
            p.send_signal(signal.SIGINT)
            try:
                p.wait(timeout=10)
            except subprocess.TimeoutExpired:
                p.kill()
                p.wait()
        log.close()


def connect(d, **kw):
    args = dict(domain=d["domain"], partition=d["partition"], transport="loopback",
                profile="table1", variant="dz", overlays=[d["overlay"]], seed=11,
                discovery_timeout_s=20.0)
    args.update(kw)
    return navsafe.connect(**args)


def test_connected_env_is_make_vec_step_by_step(dds):
    dds["start"]("a", 2)
    dds["start"]("b", 2, base_seed=5)  # the backend seeds every episode: the servers' own do not matter
    remote = connect(dds, servers=2)
    assert remote.num_envs == 4 and len(remote.servers) == 2
    assert remote.single_observation_space.shape == (remote.obs_dim,)
    local = navsafe.make_vec(profile="table1", variant="dz", overlays=[dds["overlay"]],
                             num_envs=4, seed=11)
    ro, _ = remote.reset()
    lo, _ = local.reset()
    np.testing.assert_array_equal(ro, lo)
    rng = np.random.default_rng(3)
    ended = 0
    for _ in range(150):
        act = rng.uniform(local.single_action_space.low, local.single_action_space.high,
                          size=(4, 2))
        r = remote.step(act)
        l = local.step(act)
        np.testing.assert_array_equal(r[0], l[0])
        np.testing.assert_allclose(r[1], l[1], rtol=1e-6, atol=1e-9)
        np.testing.assert_array_equal(r[2], l[2])
        np.testing.assert_array_equal(r[3], l[3])
        done = r[2] | r[3]
        assert r[4]["valid"].all()
        np.testing.assert_array_equal(r[4]["outcome"], l[4]["outcome"])
        np.testing.assert_array_equal(r[4]["final_obs"][done], l[4]["final_obs"][done])
        np.testing.assert_allclose(r[4]["episode"]["r"][done], l[4]["episode"]["r"][done],
                                   rtol=1e-6, atol=1e-9)
        np.testing.assert_array_equal(r[4]["episode"]["l"], l[4]["episode"]["l"])
        for k in ("r_s", "r_c", "r_p", "r_dz", "r_near_obstacle"):
            np.testing.assert_allclose(r[4][k], l[4][k], rtol=1e-6, atol=1e-9)
        ended += int(done.sum())
    assert ended >= 8  # max_steps 60: every slot ended at least twice
    assert remote.stats["steps"] == 150
    # The observations are the caller's own arrays.
    assert r[0].flags.writeable and r[0].flags.owndata
    with pytest.raises(ValueError, match="seed"):
        remote.reset(seed=12)
    with pytest.raises(ValueError, match="shape"):
        remote.step(np.zeros((3, 2)))
    with pytest.raises(ValueError, match="finite"):
        remote.step(np.full((4, 2), np.nan))
    remote.close()
    with pytest.raises(RuntimeError, match="closed"):
        remote.step(np.zeros((4, 2)))


def test_connect_refuses_a_mismatched_env_and_an_empty_domain(dds):
    dds["start"]("a", 2)
    with pytest.raises(ValueError, match="profile"):
        connect(dds, profile="paper", overlays=[])
    with pytest.raises((ConnectionError, RuntimeError, ValueError)):
        connect(dds, partition=dds["partition"] + "-nobody", discovery_timeout_s=1.0)
    with pytest.raises(TypeError):
        connect(dds, servers=2.5)
