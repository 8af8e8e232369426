"""One set of math functions for numpy arrays and CasADi symbols, so each model is written once."""

from __future__ import annotations

from types import SimpleNamespace
from typing import Any

import casadi as ca
import numpy as np

_NUMPY = SimpleNamespace(
    sin=np.sin,
    cos=np.cos,
    tan=np.tan,
    atan=np.arctan,
    atan2=np.arctan2,
    tanh=np.tanh,
    sign=np.sign,
    sqrt=np.sqrt,
    exp=np.exp,
    fabs=np.abs,
    fmax=np.maximum,
    fmin=np.minimum,
    if_else=np.where,
)
_CASADI = SimpleNamespace(
    sin=ca.sin,
    cos=ca.cos,
    tan=ca.tan,
    atan=ca.atan,
    atan2=ca.atan2,
    tanh=ca.tanh,
    sign=ca.sign,
    sqrt=ca.sqrt,
    exp=ca.exp,
    fabs=ca.fabs,
    fmax=ca.fmax,
    fmin=ca.fmin,
    if_else=ca.if_else,
)


def ops(*values: Any) -> SimpleNamespace:
    """The casadi namespace if any value is a CasADi type, else the numpy one."""
    if any(isinstance(v, (ca.SX, ca.MX, ca.DM)) for v in values):
        return _CASADI
    return _NUMPY


def casadi_ops() -> SimpleNamespace:
    """The CasADi namespace."""
    return _CASADI
