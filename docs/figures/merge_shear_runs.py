"""Puts two single-rule direct-shear runs of one specimen side by side, as `--joint-rule both` would have.

Usage: python3 docs/figures/merge_shear_runs.py JSC_DIR REGULAR_DIR PREFIX

Each DIR is the `--out` of `calibrate measure shear --joint-rule jsc|regular ... --json --out DIR`, run on the
same micro file (so on the same specimen, genesis being deterministic). `--joint-rule both` runs the rules one
after the other; two processes run them at once on two cores, which halved figure 7's wall time. Writes
PREFIX_result.json (the jsc result with the regular one under "regular", the layout `both` prints),
PREFIX_shear_stress.svg and PREFIX_normal_displacement.svg (both rules' curves), and PREFIX_cracks_RULE.png
(the run's crack picture, rendered). Needs matplotlib and rsvg-convert
(apt-get install -y librsvg2-bin).
"""

import csv
import json
import subprocess
import sys
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt

jsc_dir, regular_dir, prefix = Path(sys.argv[1]), Path(sys.argv[2]), sys.argv[3]
runs = {"jsc": jsc_dir, "regular": regular_dir}


def result(path):
    # `--json` prints one object on stdout; `--out` writes the same into the directory.
    return json.loads((path / "result.json").read_text())


merged = result(jsc_dir)
regular = result(regular_dir)
if merged["joint_rule"] != "jsc" or regular["joint_rule"] != "regular":
    sys.exit("the first directory must hold the jsc run and the second the regular one")

def specimen(run):
    # Genesis's wall time differs between two processes; everything else it reports is the specimen's.
    genesis = {k: v for k, v in run.get("genesis", {}).items() if k != "wall_s"}
    return run.get("balls"), run.get("bonds"), genesis


if specimen(merged) != specimen(regular):
    sys.exit("the two runs were not made on the same specimen (balls, bonds or genesis differ)")
# What `both` puts under "regular": the rule's own results, not the specimen's or the run's.
per_rule = [k for k in regular if k not in ("test", "dim", "shear_displacement_m", "shear_velocity_m_per_s",
                                             "balls", "contacts", "bonds", "wall_s", "genesis")]
merged["regular"] = {k: regular[k] for k in per_rule}
merged["wall_s"] = {"jsc": merged["wall_s"], "regular": regular["wall_s"]}
Path(f"{prefix}_result.json").write_text(json.dumps(merged, indent=2) + "\n")


def curve(path, rule):
    (name,) = sorted(path.glob(f"shear_{rule}_*.csv"))
    with open(name) as f:
        rows = list(csv.DictReader(f))
    mm = [1e3 * float(r["shear_displacement_m"]) for r in rows]
    return mm, rows


for column, scale, title, label, name in [
    ("shear_stress_pa", 1e-6, "Direct shear: shear stress", "shear stress (MPa)", "shear_stress"),
    ("normal_displacement_m", 1e3, "Direct shear: normal displacement (dilation positive)",
     "normal displacement (mm)", "normal_displacement"),
]:
    fig, ax = plt.subplots(figsize=(6.4, 4.4))
    for rule, path in runs.items():
        mm, rows = curve(path, rule)
        ax.plot(mm, [scale * float(r[column]) for r in rows], label=f"{rule}, 1 MPa")
    ax.set(title=title, xlabel="shear displacement (mm)", ylabel=label)
    ax.grid(color="#e4e4e4")
    ax.legend()
    fig.tight_layout()
    fig.savefig(f"{prefix}_{name}.svg")
    plt.close(fig)

# The kernel's crack picture draws every ball as an SVG circle, which for a 3D slab is megabytes; rendered as
# a PNG it is a fraction of that.
for rule, path in runs.items():
    (svg,) = sorted(path.glob(f"cracks_{rule}_*.svg"))
    subprocess.run(["rsvg-convert", "--zoom", "2", str(svg), "--output", f"{prefix}_cracks_{rule}.png"], check=True)
