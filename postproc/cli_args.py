"""argparse types for the project's Python commands (runs/paper, runs/crusher, runs/gap).

A number that is not one, not finite, or outside its range stops the command at once with
the option's name and what was expected (argparse prints "argument --jobs: '0' is not a whole
number >= 1" and exits with code 2), instead of starting simulations that fail later or never
end.
"""

import argparse
import math


def _typed(kind, accept, what):
    def parse(text):
        try:
            x = kind(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{text!r} is not {what}") from None
        if not (math.isfinite(x) and accept(x)):
            raise argparse.ArgumentTypeError(f"{text!r} is not {what}")
        return x
    return parse


def _name(kind):
    return "a whole number" if kind is int else "a number"


def at_least(low, kind=int):
    """A finite `kind` (int or float) >= `low`."""
    return _typed(kind, lambda x: x >= low, f"{_name(kind)} >= {low:g}")


def above(low, kind=float):
    """A finite `kind` > `low`."""
    return _typed(kind, lambda x: x > low, f"{_name(kind)} > {low:g}")
