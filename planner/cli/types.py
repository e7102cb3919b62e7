"""Argparse value types built on the :mod:`planner.options` parsers (the parsers the API
and the study files use): a bad value is one argparse error line with the parser's
message."""

from __future__ import annotations

import argparse

from planner.errors import InvalidInputError
from planner.model.contacts import parse_contact
from planner.model.files import output_path
from planner.options import parse_fraction, parse_number


def arg_type(parse):
    """An argparse type from a planner.options parser (its message, one line)."""
    def conv(text: str):
        try:
            return parse(text)
        except InvalidInputError as exc:
            raise argparse.ArgumentTypeError(str(exc)) from None
    return conv


def number(field: str, **bounds):
    """A finite number with :func:`planner.options.parse_number`'s bounds and unit."""
    return arg_type(lambda t: parse_number(field, t, **bounds))


def int_in(lo: int, hi: int):
    """An integer in [lo, hi]."""
    return arg_type(lambda t: int(parse_number("value", t, lo=lo, hi=hi, integer=True)))


finite = number("value")
fraction = arg_type(lambda t: parse_fraction("value", t))
nonneg = number("value", lo=0.0, hi=1e6)
fhat = number("f̂_I", lo=0.0, hi=1.0)
contact = arg_type(lambda t: parse_contact("--contact", t))
resolution = int_in(3, 1001)
positive_int = int_in(1, 4096)


def _output(text: str) -> str:
    output_path(text, "the path")  # an empty or blank name (the current folder) is refused
    return text


out_path = arg_type(_output)


def edges(text: str) -> int:
    """--edges: edges per contact of the classic metrics
    (:func:`planner.metrics.wrenches.parse_edges`; the metrics library, an optional
    extra, is imported here, not when the command line is built)."""
    from planner.metrics.wrenches import parse_edges

    return arg_type(parse_edges)(text)


def torque_scale(text: str) -> float:
    """--torque-scale [m] of the classic metrics
    (:func:`planner.metrics.wrenches.parse_torque_scale`)."""
    from planner.metrics.wrenches import parse_torque_scale

    return arg_type(parse_torque_scale)(text)
