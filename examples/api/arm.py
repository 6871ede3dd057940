"""A plant of n > 1 joints from Python (docs/api.md, "Plants of n joints"): the five
controllers of configs/arm_compare.yaml on the two-link arm, in memory.

Run from the repository root: ``python examples/api/arm.py [figure.png]``.
"""

import sys

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402

import ffntsm_cli as ff  # noqa: E402

# %% the five controllers on the arm, in memory
result = ff.run("configs/arm_compare.yaml")
print("joints:", ", ".join(result.joints))

# %% convergence of each joint and of |e| (table2.csv): a row per controller
table = result.to_pandas("table2")["convergence_time"].unstack("joint")
print(table.loc[result.labels, [*result.joints, "all"]].round(3).to_string())

# %% the proposed controller's largest torque on each input, and when it is applied
r = result.trajectories["proposed"]
for name in ("u1", "u2"):
    k = abs(r[name]).argmax()
    print(f"proposed: max |{name}| {abs(r[name][k]):.4f} N m at t = {r.t[k]:.3f} s")

# %% joint q2's tracking error on your own axes
fig, ax = plt.subplots(figsize=(6, 3.5))
result.plot("tracking_error", ax=ax, joint="q2")
ax.legend(fontsize=8)
ax.set_title("joint q2")
fig.tight_layout()
if len(sys.argv) > 1:
    fig.savefig(sys.argv[1], dpi=150)
