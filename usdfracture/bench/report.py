"""What every benchmark section writes: a CSV table and a PNG chart (matplotlib, no GUI)."""
from __future__ import annotations

import csv


def write_csv(path: str, rows: list[dict]) -> None:
    """Rows of dicts as CSV; the columns are every key seen, the first key of the rows first."""
    first = next(iter(rows[0])) if rows else None
    keys = sorted({k for r in rows for k in r}, key=lambda k: (k != first, k))
    with open(path, "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=keys)
        w.writeheader()
        w.writerows(rows)


def figure(width: float = 6.0, height: float = 4.2):
    """A (figure, axes) pair drawn off-screen."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt.subplots(figsize=(width, height), dpi=120)


def save(fig, ax, path: str, *, legend_size: float = 7) -> None:
    """Grid, legend, tight layout, and a PNG without the matplotlib version in its metadata."""
    import matplotlib.pyplot as plt

    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=legend_size)
    fig.tight_layout()
    fig.savefig(path, metadata={"Software": None})
    plt.close(fig)
