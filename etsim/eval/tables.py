"""``table.md``: the paper's Table 1 layout (2D block, 3D block) for our methods, the paper's rows beside."""

from __future__ import annotations

import math

import numpy as np

from etsim.eval.comparison import most_pairs, paired_block
from etsim.eval.metrics import mean_over_sequences

COLUMNS_2D = ("FA_2px", "FA_3px", "FA_5px", "TFR_2px", "TFR_3px", "TFR_5px", "RMSE_2D")
COLUMNS_3D = (
    "FA_0.10m",
    "FA_0.15m",
    "FA_0.20m",
    "TFR_0.10m",
    "TFR_0.15m",
    "TFR_0.20m",
    "E3DTrack_RMSE",
    "RMSE_3D",
)

#: Table 1 of the paper, on its own data (EvD-PointOdyssey for 2D, E-3DTrack's dataset for 3D).
PAPER_2D = {
    "DeepEvT": (0.0867, 0.1141, 0.1693, 0.0830, 0.1087, 0.1618, 35.2671),
    "ETAP": (0.2179, 0.2793, 0.3782, 0.1627, 0.2204, 0.3201, 23.2615),
    "E-TraMamba": (0.2177, 0.3835, 0.7094, 0.2134, 0.3782, 0.7050, 4.1625),
}
#: The paper's 3D "RMSE" is E-3DTrack's (mean L2 below 5 m); it has no true RMSE column.
PAPER_3D = {
    "E-RAFT + TSES": (0.0409, 0.0664, 0.0920, 0.1701, 0.2667, 0.3439, 0.4726),
    "E-RAFT + SDE": (0.1385, 0.2399, 0.3204, 0.3121, 0.4726, 0.5806, 0.3368),
    "EKLT + TSES": (0.0232, 0.0429, 0.0628, 0.1180, 0.1961, 0.2685, 0.4806),
    "EKLT + SDE": (0.1026, 0.1856, 0.2584, 0.2421, 0.3738, 0.4700, 0.4034),
    "DeepEvT + TSES": (0.0713, 0.1117, 0.1452, 0.3786, 0.4991, 0.5818, 0.3549),
    "DeepEvT + SDE": (0.2314, 0.3462, 0.4339, 0.5782, 0.7060, 0.7765, 0.1889),
    "E-3DTrack": (0.2601, 0.4179, 0.5428, 0.6928, 0.8164, 0.8772, 0.1181),
    "E-TraMamba": (0.6146, 0.7850, 0.8657, 0.7274, 0.8440, 0.9001, 0.0914),
}


def _cell(v: float) -> str:
    return "-" if v is None or (isinstance(v, float) and math.isnan(v)) else f"{v:.4f}"


def results_table(results: dict, dataset_label: str) -> str:
    """Markdown: our methods' means in the 2D and 3D blocks, then the paper's rows for reference."""
    methods = results["methods"]
    lines = [f"### 2D ({dataset_label}, split {results['split']})", ""]
    lines += ["| method | " + " | ".join(COLUMNS_2D) + " |", "|---" * (len(COLUMNS_2D) + 1) + "|"]
    for name, r in methods.items():
        lines.append(f"| {name} | " + " | ".join(_cell(r["mean"].get(c)) for c in COLUMNS_2D) + " |")
    for name, row in PAPER_2D.items():
        lines.append(f"| *{name} (paper, EvD-PointOdyssey)* | " + " | ".join(_cell(v) for v in row) + " |")
    lines += ["", f"### 3D ({dataset_label}, split {results['split']})", ""]
    lines += ["| method | " + " | ".join(COLUMNS_3D) + " |", "|---" * (len(COLUMNS_3D) + 1) + "|"]
    for name, r in methods.items():
        if "RMSE_3D" in r["mean"]:
            lines.append(f"| {name} | " + " | ".join(_cell(r["mean"].get(c)) for c in COLUMNS_3D) + " |")
    for name, row in PAPER_3D.items():
        lines.append(
            f"| *{name} (paper, E-3DTrack data)* | " + " | ".join(_cell(v) for v in (*row, None)) + " |"
        )
    return "\n".join(lines) + "\n"


#: The metrics ``table.md`` pairs against each ``--compare-to`` baseline: FA_2px is where KLT's alignment of
#: clean simulated events is the more precise, the others the paper's headline 2D and 3D metrics.
COMPARED = ("FA_2px", "FA_5px", "TFR_5px", "RMSE_2D", "TFR_0.10m", "E3DTrack_RMSE")


def comparison_table(results: dict, dataset_label: str) -> str:
    """Markdown: per ``--compare-to`` baseline, every other method's paired differences (``comparisons``)."""
    lines = []
    for baseline, methods in results.get("comparisons", {}).items():
        n, scenes = most_pairs(methods), most_pairs(methods, "groups")
        title = (
            f"### Paired against {baseline} ({dataset_label}, split {results['split']}, {n} sequences "
            f"in {scenes} scenes)"
        )
        note = (
            "Method minus baseline, averaged over the sequences; in brackets its 95 % bootstrap interval "
            "(scenes resampled, each with its sequences); then the sequences where the method is better / "
            "equal / worse (lower is better for the RMSEs)."
        )
        lines += [*paired_block(title, note, methods, [(c, c) for c in COMPARED]), ""]
    return "\n".join(lines)


#: The metrics of ``table.md``'s block by image motion.
BY_MOTION = ("FA_2px", "FA_5px", "TFR_5px", "RMSE_2D")


def motion_table(results: dict, dataset_label: str) -> str:
    """Markdown: each method's 2D means over the slowest, middle and fastest third of the sequences.

    Thirds by each sequence's median image motion per step (``results.json``'s ``motion_px_per_step``):
    a tracker's lead can hold on fast sequences and not on slow ones, which one mean over the split hides.
    """
    motion = results["motion_px_per_step"]
    ids = sorted(motion)
    speed = np.array([motion[i] for i in ids])
    lo, hi = np.percentile(speed, [100 / 3, 200 / 3])
    thirds = (
        (f"slow (<= {lo:.2f} px)", speed <= lo),
        (f"middle ({lo:.2f}-{hi:.2f} px)", (speed > lo) & (speed <= hi)),
        (f"fast (> {hi:.2f} px)", speed > hi),
    )
    lines = [
        f"### By image motion ({dataset_label}, split {results['split']})",
        "",
        "Each method's means over a third of the sequences, by their points' median image motion per step.",
        "",
        "| method | motion per step | sequences | " + " | ".join(BY_MOTION) + " |",
        "|---" * (len(BY_MOTION) + 3) + "|",
    ]
    for name, r in results["methods"].items():
        for label, chosen in thirds:
            rows = [r["sequences"][i] for i, c in zip(ids, chosen, strict=True) if c]
            mean = mean_over_sequences(rows) if rows else {}
            cells = [_cell(mean.get(c)) for c in BY_MOTION]
            lines.append(f"| {name} | {label} | {len(rows)} | " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


#: The paper's ablations (Tables 4 and 5, EvD-PointOdyssey, 3D): TFR_0.10m and its "RMSE" (E-3DTrack's).
PAPER_ABLATION = (
    ("Transformer, w 8, 2 groups", 0.5772, 0.0973),
    ("Mamba, w 8, 2 groups", 0.5661, 0.1006),
    ("Mamba, w 12, 2 groups (pos + temporal enc.)", 0.5950, 0.0921),
    ("Mamba, w 16, 2 groups", 0.5896, 0.0952),
    ("Mamba, w 12, 3 groups", 0.5920, 0.0935),
    ("Mamba, w 12, pos enc., no temporal enc.", 0.6192, 0.0911),
    ("Mamba, w 12, no pos or temporal enc.", 0.5952, 0.0960),
)
ABLATION_COLUMNS = ("FA_5px", "TFR_5px", "RMSE_2D", "TFR_0.10m", "E3DTrack_RMSE", "RMSE_3D")


def ablation_table(results: dict, dataset_label: str) -> str:
    """Markdown: one row per checkpoint with the settings the paper ablates, then the paper's rows."""
    head = ("method", "backbone", "window", "groups", "pos enc", "temporal enc", "parameters")
    lines = [f"### Ablation ({dataset_label}, split {results['split']})", ""]
    lines += ["| " + " | ".join(head + ABLATION_COLUMNS) + " |"]
    lines += ["|---" * (len(head) + len(ABLATION_COLUMNS)) + "|"]
    for name, cfg in results.get("models", {}).items():
        mean = results["methods"][name]["mean"]
        keys = ("backbone", "window", "groups", "position_encoding", "temporal_encoding")
        cells = [str(cfg[k]) for k in keys] + [f"{cfg['parameters']:,}"]
        cells += [_cell(mean.get(c)) for c in ABLATION_COLUMNS]
        lines.append(f"| {name} | " + " | ".join(cells) + " |")
    lines += [
        "",
        "The paper's ablation (EvD-PointOdyssey, its own data): TFR_0.10m and E-3DTrack's RMSE.",
        "",
    ]
    lines += ["| paper setting | TFR_0.10m | E3DTrack_RMSE |", "|---|---|---|"]
    lines += [f"| *{name}* | {tfr:.4f} | {rmse:.4f} |" for name, tfr, rmse in PAPER_ABLATION]
    return "\n".join(lines) + "\n"
