"""Batched SoA rollout: equal to vmap(simulate), sharded equal to unsharded, summaries, status."""

import dataclasses
import os
import re
import subprocess
import sys
import textwrap

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from helpers import run_xla_flags, without_run_cache

import mecanum_jax as mj
from mecanum_jax import montecarlo as mc

B, N, DT = 6, 200, 1e-3


def _tau(t, y, m):
    return m(t)


def _batch(key, per_wheel_f=False):
    p = mj.ModelParams.paper()
    k1, k2, k3 = jax.random.split(key, 3)
    f = p.f * (1 + 0.3 * jax.random.uniform(k2, (B, 4) if per_wheel_f else (B,)))
    pb = p.replace(A=p.A * (1 + 0.2 * jax.random.normal(k1, (B,))), f=f)
    ms = jax.vmap(lambda k: mj.multisine(k, amplitude=0.2, f_max=5.0))(jax.random.split(k3, B))
    return pb, ms


def _vmap_simulate(pb, s0, ms, model, integrator="rk4"):
    axes = jax.tree.map(lambda x: 0 if jnp.ndim(x) >= 1 else None, pb)

    def one(p, m):
        return mj.simulate(p, s0, _tau, DT, N, tau_args=m, model=model, integrator=integrator)

    return jax.vmap(one, in_axes=(axes, 0))(pb, ms)


# each model and each fast_trig once in the fast suite (each pair compiles its own rollout, ~10 s
# here); the two other pairs in the slow suite
@pytest.mark.parametrize("model, fast_trig", [
    ("paper", False), ("rolling", True),
    pytest.param("rolling", False, marks=pytest.mark.slow), pytest.param("paper", True, marks=pytest.mark.slow),
])
def test_rollout_equals_vmap_simulate(key, model, fast_trig):
    pb, ms = _batch(key, per_wheel_f=model == "paper")
    s0 = mj.State.from_body(mj.ModelParams.paper(), jnp.array([0.2, -0.1, 0.5]), beta=0.3)
    ref = mc.Line()
    summaries = (mc.PEAK_TORQUE, mc.position_error(ref, "dev", "max"),
                 mc.position_error(ref, "mean_dev", "mean"), mc.position_error(ref, "end", "final"))
    r = mc.rollout(pb, s0, _tau, DT, N, model=model, tau_args=ms, summaries=summaries,
                   save=mc.SavePaths(3, 20), execution=mc.Execution(fast_trig=fast_trig))
    tr = _vmap_simulate(pb, s0, ms, model)
    # the same arithmetic in another layout: XLA may fuse and contract it differently, so a few
    # ulps (1e-15 relative) are allowed even with libm's sin/cos; the polynomial sincos differs
    # from libm by about 1 ulp per step
    tol = dict(rtol=1e-12, atol=1e-14) if fast_trig else dict(rtol=1e-14, atol=1e-15)
    for name in ("phi", "dphi", "x_S", "y_S", "beta"):
        np.testing.assert_allclose(getattr(r.final, name), getattr(tr, name)[:, -1], **tol)
    dev = np.hypot(tr.x_S - jax.vmap(ref)(tr.t)[:, 0], tr.y_S - jax.vmap(ref)(tr.t)[:, 1])
    np.testing.assert_allclose(r.summaries["dev"], dev.max(axis=1), rtol=1e-10)
    np.testing.assert_allclose(r.summaries["mean_dev"], dev.mean(axis=1), rtol=1e-10)
    np.testing.assert_allclose(r.summaries["end"], dev[:, -1], rtol=1e-10)
    np.testing.assert_allclose(r.summaries["peak_torque"], np.abs(tr.tau).max(axis=(1, 2)), rtol=1e-12)
    np.testing.assert_allclose(r.peak_wheel_rate, np.abs(tr.dphi).max(axis=(1, 2)), rtol=1e-12)
    np.testing.assert_allclose(r.paths[:, :, 0], tr.x_S[:3, ::20].T, rtol=1e-12, atol=1e-15)
    np.testing.assert_allclose(r.paths[:, :, 2], tr.beta[:3, ::20].T, rtol=1e-12, atol=1e-15)
    np.testing.assert_allclose(r.t_paths, tr.t[0, ::20], rtol=1e-14)
    assert r.paths.shape == (N // 20 + 1, 3, 3)
    assert np.all(r.status == mc.OK)


def test_heun_and_batched_state0_and_constant_torque():
    p = mj.ModelParams.paper()
    x0 = jnp.linspace(0.0, 1.0, B)
    s0 = mj.State(jnp.zeros((B, 4)), jnp.tile(jnp.array([1.0, 2.0, -1.0, 0.5]), (B, 1)), x0,
                  jnp.zeros(B), jnp.linspace(-1, 1, B))
    tau = jnp.array([0.05, -0.02, 0.01, 0.03])
    tr = jax.vmap(lambda s: mj.simulate(p, s, tau, DT, N, integrator="heun"))(s0)
    for tile in (None, 4):  # also in cache blocks of 4 robots (2 tiles, 2 padded robots)
        r = mc.rollout(p, s0, tau, DT, N, integrator="heun", execution=mc.Execution(tile=tile),
                       save=mc.SavePaths(5, 50))
        np.testing.assert_allclose(r.final.dphi, tr.dphi[:, -1], rtol=1e-12)
        np.testing.assert_allclose(r.final.x_S, tr.x_S[:, -1], rtol=1e-12)
        np.testing.assert_allclose(r.paths[:, :, 0], tr.x_S[:5, ::50].T, rtol=1e-12)


def test_batched_tau_equals_per_robot(key):
    pb, ms = _batch(key)
    s0 = mj.State.zeros(jnp.float64)
    amp, freq, phase = ms.amplitude, ms.freq[0], ms.phase  # (B, 4, K), (K,), (B, 4, K)

    def soa(t, y, args):  # works on (4, B) directly
        a, f, ph = args
        return jnp.sum(a * jnp.sin(2 * jnp.pi * f * t + ph), axis=-1)

    args = (jnp.moveaxis(amp, 0, 1), freq, jnp.moveaxis(phase, 0, 1))
    r1 = mc.rollout(pb, s0, soa, DT, N, tau_args=args, batched_tau=True)
    r2 = mc.rollout(pb, s0, _tau, DT, N, tau_args=ms)
    np.testing.assert_allclose(r1.final.x_S, r2.final.x_S, rtol=1e-12, atol=1e-16)


def test_divergence_and_float32(key):
    p = mj.ModelParams.paper()
    pb = p.replace(A=jnp.array([p.A, p.A, jnp.nan]))
    r = mc.rollout(pb, mj.State.zeros(jnp.float32), jnp.full(4, 0.05), DT, 50, max_wheel_rate=1e3)
    assert r.final.x_S.dtype == jnp.float32 and r.summaries == {}
    np.testing.assert_array_equal(r.status, [mc.OK, mc.OK, mc.DIVERGED])
    r = mc.rollout(pb.replace(A=jnp.array([p.A, p.A, p.A])), mj.State.zeros(jnp.float32),
                   jnp.full(4, 0.05), DT, 50, max_wheel_rate=0.1)
    np.testing.assert_array_equal(r.status, [mc.DIVERGED] * 3)


def test_bad_inputs():
    p = mj.ModelParams.paper()
    s0 = mj.State.zeros()
    with pytest.raises(ValueError, match="n_robots"):
        mc.rollout(p, s0, jnp.zeros(4), DT, 10)
    with pytest.raises(mj.OptionError, match="tau = .*must be a callable"):
        mc.rollout(p, s0, jnp.zeros(3), DT, 10, n_robots=2)
    with pytest.raises(ValueError, match="save.every"):
        mc.rollout(p, s0, jnp.zeros(4), DT, 10, n_robots=2, save=mc.SavePaths(1, 3))
    with pytest.raises(ValueError, match="model"):
        mc.rollout(p, s0, jnp.zeros(4), DT, 10, n_robots=2, model="slip")
    with pytest.raises(ValueError, match="reduce"):
        mc.Summary("x", lambda t, y, tau: y.x_S, "median")


@pytest.mark.parametrize("kw, msg", [
    (dict(dt=0.0), "dt = 0.0: must be finite and > 0"),
    (dict(dt=float("nan")), "dt = nan"),
    (dict(n_steps=2.5), "n_steps = 2.5: must be a whole number"),
    (dict(n_steps=0), "n_steps = 0: must be an integer >= 1"),
    (dict(max_wheel_rate=-1.0), "max_wheel_rate = -1.0"),
    (dict(execution=mc.Execution(tile=0)), "execution.tile = 0"),
    (dict(save=mc.SavePaths(n=-1)), "save.n = -1"),
])
def test_concrete_arguments_are_checked_before_tracing(kw, msg):
    # each of these ran (or crashed inside XLA) on the code before the API checks
    p, s0 = mj.ModelParams.paper(), mj.State.zeros()
    args = dict(dt=DT, n_steps=10) | kw
    with pytest.raises(mj.OptionError, match=re.escape(msg)):
        mc.rollout(p, s0, jnp.zeros(4), args.pop("dt"), args.pop("n_steps"), n_robots=2, **args)


def test_old_keywords_warn_and_give_the_same_result():
    p, s0 = mj.ModelParams.paper(), mj.State.zeros()
    tau = jnp.asarray(np.linspace(-0.1, 0.1, 12).reshape(3, 4))
    new = mc.rollout(p, s0, tau, DT, 40, n_robots=3, save=mc.SavePaths(2, 10))
    with pytest.warns(DeprecationWarning, match=r"rollout\(n_paths=..., path_every=..., tile=...\) is deprecated"):
        old = mc.rollout(p, s0, tau, DT, 40, n_robots=3, n_paths=2, path_every=10, tile=-1)
    np.testing.assert_array_equal(old.paths, new.paths)
    np.testing.assert_array_equal(old.final.x_S, new.final.x_S)
    with pytest.raises(TypeError, match="unexpected keyword argument 'n_path'"):
        mc.rollout(p, s0, tau, DT, 40, n_robots=3, n_path=2)


_LINE, _EIGHT = mc.Line(t_r=0.05, t_h=0.15), mc.FigureEight(size=0.5, turn=0.5, t_r=0.05, t_h=0.15)


# each model and each reference once in the fast suite (each pair compiles a closed-loop rollout
# and simulate, ~20 s here); the two other pairs in the slow suite
@pytest.mark.parametrize("model, ref", [
    ("paper", _LINE), ("rolling", _EIGHT),
    pytest.param("rolling", _LINE, marks=pytest.mark.slow), pytest.param("paper", _EIGHT, marks=pytest.mark.slow),
], ids=["paper-line", "rolling-eight", "rolling-line", "paper-eight"])
def test_closed_loop_rollout_equals_vmap_simulate(key, model, ref):
    # the controller's time-only part (the reference and its two derivatives) is tabulated
    # once per stage time in rollout and evaluated at every stage in simulate
    b, n = 6, 200
    p = mj.ModelParams.paper()
    pb = p.replace(A=p.A * (1 + 0.2 * jax.random.uniform(key, (b,), minval=-1.0)),
                   f=p.f * jnp.linspace(0.5, 1.5, b))
    ctrl = mc.ComputedTorque(p, ref, kp=5.0, kd=50.0, tau_max=0.3, model=model)
    s0 = mc.reference_state(p, ref)
    r = mc.rollout(pb, s0, ctrl, DT, n, model=model, summaries=(mc.PEAK_TORQUE,),
                   execution=mc.Execution(fast_trig=False))
    axes = jax.tree.map(lambda x: 0 if jnp.ndim(x) else None, pb)
    sim = jax.jit(jax.vmap(lambda q: mj.simulate(q, s0, ctrl, DT, n, model=model), (axes,)))(pb)
    for name in ("x_S", "y_S", "beta", "dphi", "phi"):
        a, e = np.asarray(getattr(r.final, name)), np.asarray(getattr(sim, name))[:, -1]
        ulps = 4 * np.finfo(float).eps * max(1.0, float(np.max(np.abs(e))))  # a few ulps of the scale
        np.testing.assert_allclose(a, e, rtol=0, atol=ulps, err_msg=name)
    # the torque is a small difference of larger terms (feed-forward, PD, friction): 1e-14
    np.testing.assert_allclose(r.summaries["peak_torque"], np.max(np.abs(sim.tau), axis=(1, 2)),
                               rtol=2e-14)


@jax.tree_util.register_dataclass
@dataclasses.dataclass(frozen=True)
class _Push:
    a: jax.Array

    def __call__(self, t, y):
        return jnp.full(4, self.a)


@jax.tree_util.register_dataclass
@dataclasses.dataclass(frozen=True)
class _Pull:
    a: jax.Array

    def __call__(self, t, y):
        return jnp.full(4, -self.a)


def test_torque_classes_with_equal_fields_do_not_share_a_compilation():
    """Pytree torque classes with the same fields must not reuse each other's program."""
    p = mj.ModelParams.paper()
    s0 = mj.State.zeros()
    xa = mc.rollout(p, s0, _Push(jnp.asarray(0.1)), DT, 20, n_robots=1).final.x_S
    xb = mc.rollout(p, s0, _Pull(jnp.asarray(0.1)), DT, 20, n_robots=1).final.x_S
    assert float(xa[0]) > 0 > float(xb[0])


def test_sincos_matches_libm():
    for dtype, tol in ((np.float64, 4e-16), (np.float32, 2e-7)):
        x = np.linspace(-200.0, 200.0, 400_001).astype(dtype)
        s, c = mc.sincos(jnp.asarray(x))
        assert s.dtype == dtype
        xs = x.astype(np.float64)
        assert np.max(np.abs(np.asarray(s, np.float64) - np.sin(xs))) < tol
        assert np.max(np.abs(np.asarray(c, np.float64) - np.cos(xs))) < tol


SHARDED = textwrap.dedent("""
    import jax
    jax.config.update("jax_enable_x64", True)
    import jax.numpy as jnp, numpy as np
    import mecanum_jax as mj
    from mecanum_jax import montecarlo as mc
    assert len(jax.devices()) == 4, jax.devices()
    B = 10  # not a multiple of 4: the batch is padded
    p = mj.ModelParams.paper()
    pb = p.replace(A=p.A * (1 + 0.1 * jnp.linspace(-1, 1, B)))
    ms = jax.vmap(lambda k: mj.multisine(k, amplitude=0.2))(jax.random.split(jax.random.key(0), B))
    tau = lambda t, y, m: m(t)
    kw = dict(tau_args=ms, summaries=(mc.PEAK_TORQUE,), save=mc.SavePaths(3, 10), model="rolling")
    a = mc.rollout(pb, mj.State.zeros(), tau, 1e-3, 100, execution=mc.Execution(shard=True), **kw)
    b = mc.rollout(pb, mj.State.zeros(), tau, 1e-3, 100, execution=mc.Execution(shard=False), **kw)
    c = mc.rollout(pb, mj.State.zeros(), tau, 1e-3, 100, execution=mc.Execution(shard=True, tile=2),
                   **kw)  # + tiles
    for x, y, z in zip(jax.tree.leaves(a), jax.tree.leaves(b), jax.tree.leaves(c)):
        np.testing.assert_allclose(x, y, rtol=1e-13, atol=1e-16)
        np.testing.assert_allclose(z, y, rtol=1e-13, atol=1e-16)
    assert a.final.x_S.shape == (B,)
    c = mc.rollout(p, mj.State.zeros(), jnp.full(4, 0.05), 1e-3, 10, n_robots=12)
    assert len(c.final.x_S.sharding.device_set) == 4  # the batch really is split
    print("SHARDED-OK")
""")


def test_sharded_equals_unsharded():
    env = dict(os.environ, XLA_FLAGS=run_xla_flags("--xla_force_host_platform_device_count=4"), JAX_PLATFORMS="cpu")
    out = subprocess.run([sys.executable, "-c", SHARDED], capture_output=True, text=True, env=env,
                         timeout=300)
    assert out.returncode == 0, out.stderr[-3000:]
    assert "SHARDED-OK" in out.stdout


NO_VECTOR_DIVISION = textwrap.dedent("""
    import glob, os, re, sys
    import jax
    jax.config.update("jax_enable_x64", True)
    import jax.numpy as jnp
    import mecanum_jax as mj
    from mecanum_jax import montecarlo as mc
    p = mj.ModelParams.paper()
    dtypes = [getattr(jnp, name) for name in sys.argv[1:]]
    for model in ("paper", "rolling"):
        for dtype in dtypes:
            mc.rollout(p.astype(dtype), mj.State.zeros(dtype), jnp.full(4, 0.05, dtype), 1e-3, 5,
                       n_robots=1000, model=model, execution=mc.Execution(shard=True, tile=128))
    vector_div = re.compile(r"= f(16|32|64)\\[\\d[^\\]]*\\]\\S* divide\\(")
    dumps = glob.glob(os.path.join(os.environ["MJ_DUMP"], "*_rollout_impl*after_optimizations.txt"))
    assert len(dumps) == 2 * len(dtypes), dumps
    for f in dumps:
        bad = [ln.strip()[:120] for ln in open(f) if vector_div.search(ln)]
        assert not bad, (f, bad[:3])
    print("NO-VECTOR-DIVISION-OK")
""")


# float64 (where the regression was found) in the fast suite; float32's programs, another ~4 s
# of compiling with XLA's default flags, in the slow one
@pytest.mark.parametrize("dtype", ["float64", pytest.param("float32", marks=pytest.mark.slow)])
def test_sharded_step_has_no_vector_division(tmp_path, dtype):
    # With parameters shared by all robots, every division of the compiled sharded rollout is of
    # scalars. A division by a per-robot quantity written inside a kernel (u / (4 lambda)) was
    # fused into the vector loop of the sharded program and run per element: 1.3x slower in
    # float64 (benchmarks/RESULTS.md). Scans XLA's dump of the compiled programs.
    flags = f"--xla_force_host_platform_device_count=2 --xla_dump_to={tmp_path} --xla_dump_hlo_as_text"
    # without the run's compilation cache: a program loaded from it is not compiled, so not dumped
    env = dict(without_run_cache(os.environ), XLA_FLAGS=flags, JAX_PLATFORMS="cpu", MJ_DUMP=str(tmp_path))
    out = subprocess.run([sys.executable, "-c", NO_VECTOR_DIVISION, dtype], capture_output=True, text=True,
                         env=env, timeout=300)
    assert out.returncode == 0, out.stderr[-3000:]
    assert "NO-VECTOR-DIVISION-OK" in out.stdout


DISTRIBUTED = textwrap.dedent("""
    import sys
    import jax
    jax.config.update("jax_enable_x64", True)
    jax.config.update("jax_cpu_collectives_implementation", "gloo")
    port, pid = sys.argv[1], int(sys.argv[2])
    jax.distributed.initialize(coordinator_address=f"localhost:{port}", num_processes=2,
                               process_id=pid, initialization_timeout=120)
    import jax.numpy as jnp, numpy as np
    import mecanum_jax as mj
    from mecanum_jax import montecarlo as mc
    assert jax.process_count() == 2 and len(jax.devices()) == 2 and len(jax.local_devices()) == 1
    B = 7  # odd: padded, and split unevenly over the two processes
    p = mj.ModelParams.paper()
    pb = p.replace(A=p.A * (1 + 0.1 * jnp.linspace(-1, 1, B)))
    tau = jnp.asarray(np.linspace(-0.1, 0.1, 4 * B).reshape(B, 4))
    r = mc.rollout(pb, mj.State.zeros(), tau, 1e-3, 50, model="rolling", save=mc.SavePaths(3, 10),
                   summaries=(mc.PEAK_TORQUE,))
    x = np.asarray(r.final.x_S)  # every process holds the whole result
    assert x.shape == (B,) and r.paths.shape == (6, 3, 3)
    np.save(sys.argv[3], np.concatenate([x, np.asarray(r.final.dphi).ravel(),
                                         np.asarray(r.paths).ravel(), r.summaries["peak_torque"]]))
    jax.distributed.shutdown()
    print("DISTRIBUTED-OK", pid)
""")


def test_two_processes_with_jax_distributed(tmp_path):
    # the several-hosts path of the README, on one host: two processes, one CPU device each,
    # jax.distributed with gloo collectives over localhost; both get the one-process result
    import socket

    with socket.socket() as s:
        s.bind(("localhost", 0))
        port = s.getsockname()[1]
    env = dict(os.environ, XLA_FLAGS=run_xla_flags(), JAX_PLATFORMS="cpu")  # one device each
    procs = [subprocess.Popen([sys.executable, "-c", DISTRIBUTED, str(port), str(i), str(tmp_path / f"{i}.npy")],
                              stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env)
             for i in range(2)]
    outs = [pr.communicate(timeout=300) for pr in procs]
    for pr, (out, err) in zip(procs, outs, strict=True):
        assert pr.returncode == 0 and "DISTRIBUTED-OK" in out, err[-3000:]
    B = 7
    p = mj.ModelParams.paper()
    pb = p.replace(A=p.A * (1 + 0.1 * jnp.linspace(-1, 1, B)))
    tau = jnp.asarray(np.linspace(-0.1, 0.1, 4 * B).reshape(B, 4))
    r = mc.rollout(pb, mj.State.zeros(), tau, 1e-3, 50, model="rolling", save=mc.SavePaths(3, 10),
                   summaries=(mc.PEAK_TORQUE,), execution=mc.Execution(shard=False))
    ref = np.concatenate([np.asarray(r.final.x_S), np.asarray(r.final.dphi).ravel(),
                          np.asarray(r.paths).ravel(), r.summaries["peak_torque"]])
    for i in range(2):
        np.testing.assert_allclose(np.load(tmp_path / f"{i}.npy"), ref, rtol=1e-13, atol=1e-16)


def test_feedforward_controller_rollout_equals_vmap_simulate():
    # feedback=False: a torque of time only, broadcast over the robots (summaries see (4, n))
    b, n = 3, 100
    p = mj.ModelParams.paper()
    pb = p.replace(A=p.A * jnp.linspace(0.8, 1.2, b))
    ref = mc.Line(t_r=0.05, t_h=0.15)
    ctrl = mc.ComputedTorque(p, ref, feedback=False)
    s0 = mc.reference_state(p, ref)
    r = mc.rollout(pb, s0, ctrl, DT, n, summaries=(mc.PEAK_TORQUE,), execution=mc.Execution(fast_trig=False))
    axes = jax.tree.map(lambda x: 0 if jnp.ndim(x) else None, pb)
    sim = jax.jit(jax.vmap(lambda q: mj.simulate(q, s0, ctrl, DT, n), (axes,)))(pb)
    np.testing.assert_allclose(r.final.x_S, sim.x_S[:, -1], rtol=1e-14, atol=1e-16)
    np.testing.assert_allclose(r.summaries["peak_torque"], np.max(np.abs(sim.tau), axis=(1, 2)), rtol=1e-14)
