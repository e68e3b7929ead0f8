#!/usr/bin/python3
"""The paper's claims judged on several reproductions, side by side.

Reads the "claims" of each OUT/table1.json (written by `trajaug reproduce`;
eval/claims.h says how a claim is judged) and prints one markdown table: a row
per claim, per reproduction its effect (A/B - 1, mean over seeds), the 95%
bootstrap interval over seeds and the verdict.

usage: claims_table.py LABEL=OUT [LABEL=OUT ...]
"""
import json
import os
import sys


def main():
    if len(sys.argv) < 2 or any("=" not in a for a in sys.argv[1:]):
        raise SystemExit(__doc__)
    runs = []
    for arg in sys.argv[1:]:
        label, out = arg.split("=", 1)
        path = os.path.join(out, "table1.json")
        try:
            with open(path, encoding="utf-8") as f:
                table = json.load(f)
        except OSError as e:
            raise SystemExit(f"{path}: cannot read ({e.strerror}); run trajaug reproduce --out {out} first")
        if "claims" not in table:
            raise SystemExit(f"{path}: no claims (format_version {table.get('format_version')}; expected 3 or later)")
        runs.append((label, table))
    claims = runs[0][1]["claims"]
    header = "| claim | paper |" + "".join(f" {label} (seeds {t['seeds']}) |" for label, t in runs)
    print(header)
    print("|---|---|" + "---|" * len(runs))
    for i, c in enumerate(claims):
        pa, pb = c["paper_a"], c["paper_b"]
        paper = f"{100.0 * (pa / pb - 1.0):+.0f}%" if pb else "—"
        row = f"| {c['text']} | {paper} |"
        for _, t in runs:
            v = t["claims"][i]
            if v["id"] != c["id"]:
                raise SystemExit(f"the reproductions list other claims ({v['id']} vs {c['id']})")
            if v["verdict"] == "not measured":
                row += " — |"
                continue
            effect = f"{100.0 * v['effect']:+.0f}% [{100.0 * v['ci_low']:+.0f}, {100.0 * v['ci_high']:+.0f}]"
            row += f" {effect} **{v['verdict']}** |"
        print(row)


if __name__ == "__main__":
    main()
