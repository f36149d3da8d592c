"""The one place the post-processing writes a matplotlib figure: headless (Agg: batch jobs
have no display), saved and closed (a report draws dozens of figures; unclosed ones pile up)."""

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402


def save(fig, path, dpi=110):
    """Writes `fig` to `path` (the format from its suffix), closes it, returns `path`."""
    fig.savefig(path, dpi=dpi)
    plt.close(fig)
    return path
