"""Write (or check) the tables that README.md embeds from the committed results/.

The README's tables sit between markers such as ``<!-- table2:sip_compare -->`` and
``<!-- /table2:sip_compare -->``; this script renders them from
``results/<run>/table2.csv`` so that the README can never drift from the code:

    python tools/readme_tables.py          # rewrite the blocks in README.md
    python tools/readme_tables.py --check  # exit 1 if README.md is out of date (CI test)
"""

from __future__ import annotations

import csv
import re
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
BLOCK = re.compile(
    r"(<!-- (table[23]|readings|sim1_table|ablation|ablation_claims):([A-Za-z0-9_.-]+) -->\n)"
    r"(.*?)(<!-- /\2:\3 -->)", re.S)


def _num(text: str, digits: int) -> str:
    if text in ("", "nan"):
        return "—"
    return f"{float(text):.{digits}g}"


def _ablation_cell(r: dict) -> str:
    t = float(r["median_convergence_time"])
    time = "never" if t == float("inf") else f"{t:.4g} s"
    tv = float(r["median_tv"])
    return (f"{time}, TV {'inf' if tv == float('inf') else f'{tv:.4g}'}, "
            f"{r['failed']}/{r['samples']} failed")


def render(kind: str, run: str, root: Path = ROOT) -> str:
    """Markdown table of ``results/<run>/<kind>.csv``."""
    with open(root / "results" / run / f"{kind}.csv", newline="", encoding="utf-8") as fh:
        rows = list(csv.DictReader(fh))
    if kind == "table2":
        head = ["controller", "parameters", "convergence (s)", "paper (s)", "difference (s)",
                "bound (s)", "paper bound (s)"]
        body = [[r["controller"], r["source"], _num(r["convergence_time"], 4),
                 _num(r["paper_convergence_time"], 4), _num(r["difference"], 2),
                 _num(r["t_max"], 4), _num(r["paper_bound"], 4)] for r in rows]
    elif kind == "sim1_table":
        head = ["case", "alpha1 = beta1", "m1", "m2", "simulated (s)", "exact to 1e-6 (s)",
                "exact T(1) (s)", "T_max (7) (s)", "T_max (5) (s)", "same trajectory as"]
        body = [[r["case"], _num(r["l1"], 3), _num(r["m1"], 3), _num(r["m2"], 3),
                 _num(r["simulated_settling_time"], 5), _num(r["exact_time_to_threshold"], 5),
                 _num(r["exact_settling_time"], 5), _num(r["tmax_theorem1"], 4),
                 _num(r["tmax_lemma1"], 4), r["identical_to"] or "—"] for r in rows]
    elif kind == "readings":
        head = ["derivative term of (33)", "threshold on abs(e1)", "mode", "convergence (s)",
                "minus paper's 1.32 s", "max abs(e1), second half"]
        body = [[r["derivative_term"], r["threshold"], r["mode"].replace("_", " "),
                 _num(r["convergence_time"], 4), _num(r["difference"], 2),
                 _num(r["max_e1_second_half"], 3)] for r in rows]
    elif kind == "ablation":
        labels = list(dict.fromkeys(r["label"] for r in rows))
        head = ["condition", *labels]
        body = []
        for cond in dict.fromkeys(r["condition"] for r in rows):
            cells = {r["label"]: r for r in rows if r["condition"] == cond}
            body.append([cond, *(_ablation_cell(cells[lb]) for lb in labels)])
    elif kind == "ablation_claims":
        claims = list(dict.fromkeys(r["claim"] for r in rows))
        head = ["condition", *(c.replace("_", " ") for c in claims)]
        body = []
        for cond in dict.fromkeys(r["condition"] for r in rows):
            held = {r["claim"]: r["holds"] for r in rows if r["condition"] == cond}
            body.append([cond, *("yes" if held[c] == "true" else "no" for c in claims)])
    else:
        head = ["controller", "TV", "paper TV", "TV ratio", "paper TV ratio", "effort",
                "paper effort", "effort ratio", "paper effort ratio"]
        body = [[r["controller"], _num(r["tv"], 6), _num(r["paper_tv"], 6),
                 _num(r["tv_ratio"], 3), _num(r["paper_tv_ratio"], 3), _num(r["effort"], 6),
                 _num(r["paper_effort"], 6), _num(r["effort_ratio"], 3),
                 _num(r["paper_effort_ratio"], 3)] for r in rows]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    lines += ["| " + " | ".join(b) + " |" for b in body]
    return "\n".join(lines) + "\n"


def update(text: str, root: Path = ROOT) -> str:
    """README text with every marked block re-rendered."""
    return BLOCK.sub(lambda m: m.group(1) + render(m.group(2), m.group(3), root) + m.group(5),
                     text)


def main(argv: list[str]) -> int:
    readme = ROOT / "README.md"
    text = readme.read_text(encoding="utf-8")
    new = update(text)
    if "--check" in argv:
        if new != text:
            print("README.md tables differ from results/: run python tools/readme_tables.py",
                  file=sys.stderr)
            return 1
        return 0
    readme.write_text(new, encoding="utf-8")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
