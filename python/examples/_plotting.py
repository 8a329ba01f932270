"""matplotlib for the examples, or None when it is not installed (the examples then only print)."""

from __future__ import annotations


def pyplot():
    """matplotlib.pyplot with the file-only Agg backend, or None (after saying so)."""
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        print('matplotlib is not installed (pip install "./python[plot]" or pip install matplotlib): no figure drawn')
        return None
    return plt


def save(fig, path: str) -> None:
    """Lay out `fig`, write it to `path` (creating its directory, e.g. out/) and say so."""
    import os

    os.makedirs(os.path.dirname(path) or ".", exist_ok=True)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    print(f"wrote {path}")
