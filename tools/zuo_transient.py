"""Why Zuo's law ends one adaptive arm-evidence trajectory in a step-size underflow.

``configs/arm_evidence.yaml`` on the adaptive integrator at ``|x0|`` up to 1000 (the
overrides below, as in docs/multi_joint.md) leaves one of Zuo's 100 states failed with
"step-size underflow at t = 5.7e-13 s". This script finds that state, prints the closed
loop's acceleration there for each controller, the time Zuo's would take to bring the rates
to zero, the eigenvalues of the closed loop's Jacobian (central differences) and the same
trajectory at two tolerances. Run: ``python tools/zuo_transient.py`` (about 30 s).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ffntsm_cli.app.joint_evidence import initial_states
from ffntsm_cli.app.joint_runner import build_joint
from ffntsm_cli.config import load_experiment
from ffntsm_cli.engine.adaptive.joints import JointBand, JointClosedLoop, joint_settling_batch

CONFIG = Path(__file__).resolve().parents[1] / "configs" / "arm_evidence.yaml"
OVERRIDES = ["simulation.integrator=adaptive", "simulation.control_update=continuous",
             "simulation.rtol=1e-4", "simulation.atol=1e-7", "evidence.n=100",
             "evidence.r_max=1000"]


def experiment():
    """The evidence's experiment with :data:`OVERRIDES` and its built plugins."""
    exp, _ = load_experiment(CONFIG, overrides=OVERRIDES)
    return exp, build_joint(exp)


def settle(exp, built, label, states, rtol, atol):
    """The adaptive evidence's batch of ``label`` from ``states`` at ``rtol``, ``atol``."""
    vlaw = built.laws[[c["label"] for c in exp.controllers].index(label)]
    cfg = exp.evidence
    return joint_settling_batch(built.plant, vlaw, built.references, built.disturbance,
                                np.atleast_2d(states), t_max=cfg.t_max,
                                band=JointBand(cfg.threshold, cfg.threshold2), rtol=rtol,
                                atol=atol, max_step=exp.simulation.max_step)


def transient(exp, built, x) -> dict:
    """Per controller at the state ``x`` (2n,): ``(q'', min |q'_i| / |q''_i|, the largest
    real part of the closed loop's Jacobian's eigenvalues)``, the Jacobian by central
    differences."""
    out = {}
    for entry, vlaw in zip(exp.controllers, built.laws, strict=True):
        loop = JointClosedLoop(built.plant, vlaw, built.references, built.disturbance)

        def rate(y, loop=loop):
            f = np.empty((y.size, 1))
            loop.rate(np.array([0.0]), y[:, None].copy(), f)
            return f.ravel()

        f0, n = rate(x), x.size // 2
        jac = np.empty((x.size, x.size))
        for j in range(x.size):
            h = 1e-7 * max(1.0, abs(x[j]))
            up, down = x.copy(), x.copy()
            up[j] += h
            down[j] -= h
            jac[:, j] = (rate(up) - rate(down)) / (2 * h)
        out[entry["label"]] = (f0[n:], float(np.min(np.abs(x[n:]) / np.abs(f0[n:]))),
                               float(np.linalg.eigvals(jac).real.max()))
    return out


def main() -> None:
    exp, built = experiment()
    sim = exp.simulation
    r, x0, _ = initial_states(exp.evidence, built.plant)
    res = settle(exp, built, "zuo", x0, sim.rtol, sim.atol)
    bad = np.flatnonzero(res.failed)
    print(f"Zuo, {len(x0)} states, rtol {sim.rtol:g}: {len(bad)} failed")
    if not bad.size:
        return
    i = int(bad[0])
    x = x0[i]
    print(f"state {i}: |x0| = {r[i]:.1f}, q = {x[:2].round(1)}, q' = {x[2:].round(1)}: "
          f"{res.reason[i]}")
    for label, (qdd, ttz, eig) in transient(exp, built, x).items():
        print(f"  {label:9s} q'' = ({', '.join(f'{v:.3g}' for v in qdd)}) rad/s^2, "
              f"|q'|/|q''| = {ttz:.2g} s, largest Re(eigenvalue) {eig:.3g} 1/s")
    for rtol, atol in ((sim.rtol, sim.atol), (1e-3, 1e-5)):
        one = settle(exp, built, "zuo", x, rtol, atol)
        print(f"  that state alone at rtol {rtol:g}, atol {atol:g}: {one.status[0]}"
              + (f" ({one.reason[0]})" if one.reason[0] else ""))


if __name__ == "__main__":
    main()
