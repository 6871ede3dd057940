"""Turn a settling-time budget into gains, then check them in simulation.

    python examples/design_for_budget.py [BUDGET_SECONDS]

Scales the proposed controller's speed gains (alpha1, beta1, alpha2, beta2) of the paper's
Section IV by one common factor so that the Theorem 2 bound (eq. (20), printed reading) equals
the budget, runs Simulation 2 with those gains, and prints the bound beside the measured
convergence time. The same design is ``ffntsm bound --target BUDGET --free alpha1,beta1,...``.
"""

from __future__ import annotations

import sys
import tempfile
from pathlib import Path

from ffntsm_cli.bounds import design_gains, theorem2_tmax
from ffntsm_cli.runner import run_experiment

ROOT = Path(__file__).resolve().parents[1]
PAPER = {"alpha1": 1.0, "beta1": 1.0, "alpha2": 1.0, "beta2": 1.0,
         "m1": 9 / 5, "m2": 5 / 9, "n1": 9 / 5, "n2": 5 / 9}
FREE = ("alpha1", "beta1", "alpha2", "beta2")


def main(budget: float) -> None:
    gains = design_gains(theorem2_tmax, PAPER, FREE, budget)
    bound = theorem2_tmax(**gains).t_max
    overrides = [f"controllers.0.{name}={gains[name]!r}" for name in FREE]
    with tempfile.TemporaryDirectory() as tmp:
        res = run_experiment(ROOT / "configs" / "sip_proposed.yaml", overrides=overrides,
                             out=Path(tmp) / "run")
    measured = res.rows[0]["convergence_time"]
    print(f"budget {budget:g} s: gains scaled by {gains['alpha1'] / PAPER['alpha1']:.6g}")
    print(f"Theorem 2 bound {bound:.6f} s, measured convergence {measured:.4f} s "
          f"({'within' if measured <= bound else 'OVER'} the bound)")


if __name__ == "__main__":
    main(float(sys.argv[1]) if len(sys.argv) > 1 else 3.0)
