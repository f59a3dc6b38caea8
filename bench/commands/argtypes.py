"""argparse value types and arguments shared by the commands: a bad value is argparse's one-line error (or
a HandEyeError the CLI prints as one line), exit code 2."""

from __future__ import annotations

import argparse

from handeye_bench.formulations import formulation
from handeye_bench.formulations.errors import HandEyeError

from handeye_bench.calibration import GENERAL_OPTIONS
from handeye_bench.methods import get_method


def seed(text: str) -> int:
    """A random seed: an integer in [0, 2⁶⁴) (numpy's SeedSequence takes no negative seeds)."""
    try:
        v = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"seed must be an integer, got {text!r}") from None
    if not 0 <= v < 2**64:
        raise argparse.ArgumentTypeError(f"seed must be in [0, 2**64), got {v}")
    return v


def add_option_argument(p: argparse.ArgumentParser) -> None:
    """``--option NAME=VALUE`` (repeatable): any declared option of the method's formulation or of the method,
    for every command that runs a method (``calibrate``, ``time``); read by :func:`declared_options`."""
    p.add_argument("--option", action="append", default=[], metavar="NAME=VALUE",
                   help="a build option of the method's formulation or an option of the method itself, by its "
                        "declared name (e.g. gauge=false for *-dq, max_iter=50 for hd); repeatable")


def declared_options(method: str, pairs: list[str]) -> dict[str, object]:
    """``--option NAME=VALUE`` → {name: value}, each value read by the declared option of that name (of the
    method's formulation, else of the method; :meth:`OptionSpec.from_text`). A name neither declares is
    refused here, naming the options the method takes (the command's own settings, e.g. ``--setup`` or
    ``--time-limit``, have their flags and cannot be given twice this way)."""
    m = get_method(method)
    specs = {s.name: (s, f"formulation {m.formulation!r}") for s in formulation(m.formulation).options} \
        if m.formulation else {}
    specs.update({s.name: (s, f"method {method!r}") for s in m.params if s.name not in specs})
    out: dict[str, object] = {}
    for pair in pairs:
        name, eq, text = pair.partition("=")
        name = name.strip()
        if not eq or not name:
            raise HandEyeError(f"--option {pair!r}: write NAME=VALUE")
        if name in out:
            raise HandEyeError(f"--option {name}: given twice")
        spec = specs.get(name)
        if spec is None and name in GENERAL_OPTIONS + ("solver", "profile", "setup", "bootstrap"):
            flag = "--" + name.replace("_", "-")
            raise HandEyeError(f"--option {name}: {name!r} is a setting of the command, not an option of method "
                               f"{method!r}: where the command has a flag for it, give it there ({flag}; see --help)")
        if spec is None:
            takes = f"its options: {', '.join(specs)}" if specs else "it takes no options"
            raise HandEyeError(f"option {name!r} does not apply to method {method!r} ({takes})")
        out[name] = spec[0].from_text(text, spec[1])
    return out


def formulation_and_method_options(method: str, options: dict[str, object]) -> dict[str, object]:
    """``options`` (from :func:`declared_options`) as keyword arguments of :func:`handeye_bench.methods.parse`:
    the names the method's formulation declares under ``formulation``, the others as the method's own."""
    m = get_method(method)
    names = {s.name for s in formulation(m.formulation).options} if m.formulation else set()
    out: dict[str, object] = {k: v for k, v in options.items() if k not in names}
    form = {k: v for k, v in options.items() if k in names}
    return {**out, "formulation": form} if form else out
