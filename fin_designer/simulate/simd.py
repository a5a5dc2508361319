"""Explicit SIMD lanes for numba: a vector of ``W`` float64 values that compiles to LLVM ``<W x double>``.

The step (:mod:`.fast`) and the equations (:mod:`.dynamics`) are written once on the helpers
below, and numba compiles them twice, per argument type: on floats and 1-D arrays for the scalar
kernel (one design), and on ``vec`` and (n, W) arrays for the lane kernel (:mod:`.lanes`, ``W``
designs in lockstep, one a lane). numba itself has no vector type, and LLVM's auto-vectoriser does
not help with the kernel's short loops over lanes (it fully unrolls a constant trip count first,
and numba keeps the SLP vectoriser off), so this module adds one, with the low-level extension API:

    vec             the numba type; ``+ - * /``, unary ``-``, ``< <= > >= == !=`` with vectors or
                    scalars (a scalar is broadcast to every lane); comparisons give a ``mask``
    mask            lane-wise booleans: ``&``, ``|``, ``not_``
    fill(like, x)   x in every lane if ``like`` is a vec, else the float x
    load(a, i)      row ``a[i, :W]`` of a C-contiguous float64 array ``a`` of shape (n, W); a[i] of a 1-D one
    store(a, i, v)  ``a[i, :W] = v``; a[i] = v on a 1-D array
    select(m, a, b) lane-wise ``a if m else b`` (m a mask, or a bool with floats)
    sqrt, fabs, floor
    width(v)        W for a vec, 1 for a float
    lane(v, k)      lane k as a float;  put(v, k, x): v with lane k set to x (a float: x itself)
    any_(m)         whether any lane is set

On floats every helper is the plain scalar operation, and on vectors the lane-wise IEEE operation
of it: no fused multiply-add, no reassociation (no fast-math flags are set), so a lane computes
bit for bit what the same code computes on floats, whatever the other lanes hold. Branches of a
generic function are selects: both sides are computed and each lane keeps its own. LLVM
legalises ``<8 x double>`` to two AVX2 or one AVX-512 register (four SSE2 ones on an old x86-64),
with the same results.

With ``NUMBA_DISABLE_JIT=1`` the same functions run on numpy arrays of shape (W,) and on floats:
the kernels then run as plain Python (slowly) with the same semantics.
"""

from __future__ import annotations

import functools
import math
import operator

import numpy as np
from llvmlite import ir
from numba.core import cgutils, types
from numba.core.extending import lower_builtin, models, overload, register_model, type_callable
from numba.core.typing.templates import AbstractTemplate, infer_global, signature

W = 8  # lanes per vector


# ---------------------------------------------------------------------------- Python semantics
# (used as they are under NUMBA_DISABLE_JIT; jitted code gets the lowerings below)

def fill(like, x):
    return np.full(W, float(x)) if np.ndim(like) else float(x)


def load(a, i):
    return a[i, :W].copy() if a.ndim == 2 else float(a[i])


def store(a, i, v):
    if a.ndim == 2:
        a[i, :W] = v
    else:
        a[i] = v


def select(m, a, b):
    return np.where(m, a, b) if np.ndim(m) else (a if m else b)


def sqrt(v):
    return np.sqrt(v)


def fabs(v):
    return np.abs(v)


def floor(v):
    return np.floor(v)


def not_(m):
    return np.logical_not(m)


def width(v):
    return W if np.ndim(v) else 1


def lane(v, k):
    return float(v[k]) if np.ndim(v) else float(v)


def put(v, k, x):
    if not np.ndim(v):
        return float(x)
    out = np.array(v, dtype=np.float64)
    out[k] = x
    return out


def any_(m):
    return bool(np.any(m))


# ---------------------------------------------------------------------------- numba types
class VecType(types.Type):
    def __init__(self):
        super().__init__(name=f"f64x{W}")


class MaskType(types.Type):
    def __init__(self):
        super().__init__(name=f"maskx{W}")


vec = VecType()
mask = MaskType()
_LV = ir.VectorType(ir.DoubleType(), W)
_LM = ir.VectorType(ir.IntType(1), W)


@register_model(VecType)
class _VecModel(models.PrimitiveModel):
    def __init__(self, dmm, fe_type):
        super().__init__(dmm, fe_type, _LV)


@register_model(MaskType)
class _MaskModel(models.PrimitiveModel):
    def __init__(self, dmm, fe_type):
        super().__init__(dmm, fe_type, _LM)


def _is_scalar(t):
    return isinstance(t, (types.Float, types.Integer, types.Boolean))


def _splat_ir(builder, x):
    v = builder.insert_element(ir.Constant(_LV, ir.Undefined), x, ir.Constant(ir.IntType(32), 0))
    return builder.shuffle_vector(v, ir.Constant(_LV, ir.Undefined), ir.Constant(ir.VectorType(ir.IntType(32), W), None))


def _as_vec(context, builder, ty, val):
    if ty == vec:
        return val
    return _splat_ir(builder, context.cast(builder, val, ty, types.float64))


def _typer(fn, rule):
    @type_callable(fn)
    def _t(context):
        return rule


# ---------------------------------------------------------------------------- arithmetic
_ARITH = {operator.add: "fadd", operator.sub: "fsub", operator.mul: "fmul", operator.truediv: "fdiv",
          operator.iadd: "fadd", operator.isub: "fsub", operator.imul: "fmul", operator.itruediv: "fdiv"}
_CMP = {operator.lt: "<", operator.le: "<=", operator.gt: ">", operator.ge: ">=", operator.eq: "==",
        operator.ne: "!="}


def _binary(op, result, emit, operand_types):
    """Type ``op`` on a vec and a vec or scalar (either side) as ``result``; lower it with ``emit``
    on the two operands broadcast to vectors."""

    class _T(AbstractTemplate):
        key = op

        def generic(self, args, kws):
            if len(args) != 2 or kws:
                return None
            a, b = args
            if (a == vec and (b == vec or _is_scalar(b))) or (b == vec and _is_scalar(a)):
                return signature(result, a, b)
            return None

    infer_global(op)(_T)

    def impl(context, builder, sig, args):
        return emit(builder, _as_vec(context, builder, sig.args[0], args[0]),
                    _as_vec(context, builder, sig.args[1], args[1]))

    for ta, tb in operand_types:
        lower_builtin(op, ta, tb)(impl)


_NUMERIC = ((VecType, VecType), (VecType, types.Number), (types.Number, VecType))
_ARITH_TYPES = _NUMERIC + ((VecType, types.Boolean), (types.Boolean, VecType))


for _op, _instr in _ARITH.items():
    _binary(_op, vec, (lambda instr: lambda builder, a, b: getattr(builder, instr)(a, b))(_instr), _ARITH_TYPES)
for _op, _sym in _CMP.items():
    _binary(_op, mask, (lambda sym: lambda builder, a, b: (builder.fcmp_ordered(sym, a, b) if sym != "!="
                                                            else builder.fcmp_unordered(sym, a, b)))(_sym), _NUMERIC)


@infer_global(operator.neg)
class _Neg(AbstractTemplate):
    def generic(self, args, kws):
        if len(args) == 1 and args[0] == vec:
            return signature(vec, vec)
        return None


@lower_builtin(operator.neg, VecType)
def _neg(context, builder, sig, args):
    return builder.fneg(args[0])


def _mask_template(op):
    class _T(AbstractTemplate):
        key = op

        def generic(self, args, kws):
            if len(args) == 2 and args[0] == mask and args[1] == mask:
                return signature(mask, *args)
            return None
    return _T


for _op, _instr in ((operator.and_, "and_"), (operator.or_, "or_"), (operator.iand, "and_"),
                    (operator.ior, "or_")):
    infer_global(_op)(_mask_template(_op))
    lower_builtin(_op, MaskType, MaskType)(
        (lambda instr: lambda context, builder, sig, args: getattr(builder, instr)(args[0], args[1]))(_instr))
_typer(not_, lambda m: mask if m == mask else None)


@lower_builtin(not_, MaskType)
def _not(context, builder, sig, args):
    return builder.not_(args[0])


# ---------------------------------------------------------------------------- named functions

def _row_pointer(context, builder, aryty, ary, idx, idxty):
    arr = context.make_array(aryty)(context, builder, ary)
    i = context.cast(builder, idx, idxty, types.intp)
    ptr = cgutils.get_item_pointer2(context, builder, arr.data, cgutils.unpack_tuple(builder, arr.shape),
                                    cgutils.unpack_tuple(builder, arr.strides), aryty.layout,
                                    [i, ir.Constant(ir.IntType(64), 0)], wraparound=False)
    return builder.bitcast(ptr, _LV.as_pointer())


def _is_rows(a):
    return isinstance(a, types.Array) and a.ndim == 2 and a.dtype == types.float64 and a.layout == "C"


_typer(load, lambda a, i: vec if _is_rows(a) and isinstance(i, types.Integer) else None)
_typer(store, lambda a, i, v: types.none if _is_rows(a) and isinstance(i, types.Integer) and v == vec else None)


@lower_builtin(load, types.Array, types.Integer)
def _load(context, builder, sig, args):
    ptr = _row_pointer(context, builder, sig.args[0], args[0], args[1], sig.args[1])
    return builder.load(ptr, align=8)


@lower_builtin(store, types.Array, types.Integer, VecType)
def _store(context, builder, sig, args):
    ptr = _row_pointer(context, builder, sig.args[0], args[0], args[1], sig.args[1])
    builder.store(args[2], ptr, align=8)
    return context.get_dummy_value()


@type_callable(select)
def _select_type(context):
    def typer(m, a, b):
        if m == mask and (a == vec or _is_scalar(a)) and (b == vec or _is_scalar(b)):
            return vec
        return None
    return typer


@lower_builtin(select, MaskType, types.Any, types.Any)
def _select(context, builder, sig, args):
    a = _as_vec(context, builder, sig.args[1], args[1])
    b = _as_vec(context, builder, sig.args[2], args[2])
    return builder.select(args[0], a, b)


def _unary_intrinsic(fn, name):
    _typer(fn, lambda v: vec if v == vec else None)

    @lower_builtin(fn, VecType)
    def _impl(context, builder, sig, args):
        f = cgutils.get_or_insert_function(builder.module, ir.FunctionType(_LV, [_LV]), f"llvm.{name}.v{W}f64")
        return builder.call(f, args)


_unary_intrinsic(sqrt, "sqrt")
_unary_intrinsic(fabs, "fabs")
_unary_intrinsic(floor, "floor")

_typer(lane, lambda v, k: types.float64 if v == vec and isinstance(k, types.Integer) else None)
_typer(put, lambda v, k, x: vec if v == vec and isinstance(k, types.Integer) and _is_scalar(x) else None)


@lower_builtin(lane, VecType, types.Integer)
def _lane(context, builder, sig, args):
    return builder.extract_element(args[0], context.cast(builder, args[1], sig.args[1], types.int32))


@lower_builtin(put, VecType, types.Integer, types.Number)
def _put(context, builder, sig, args):
    x = context.cast(builder, args[2], sig.args[2], types.float64)
    return builder.insert_element(args[0], x, context.cast(builder, args[1], sig.args[1], types.int32))


_typer(any_, lambda m: types.boolean if m == mask else None)


@lower_builtin(any_, MaskType)
def _any(context, builder, sig, args):
    bits = builder.bitcast(args[0], ir.IntType(W))
    return builder.icmp_unsigned("!=", bits, ir.Constant(ir.IntType(W), 0))


# ---------------------------------------------------------------------------- on floats
# The same helpers on floats and 1-D arrays (the scalar kernel): numba picks these overloads by
# argument type; on vectors the lowerings above apply.
def _on_floats(fn, accepts):
    def register(impl):
        @functools.wraps(impl)  # numba checks the typing function's signature against impl's
        def typing(*args):
            return impl if accepts(*args) else None

        overload(fn)(typing)
        return impl
    return register


def _float(x):
    return isinstance(x, types.Float)


def _flat(a):
    return isinstance(a, types.Array) and a.ndim == 1


@_on_floats(fill, lambda like, x: not like == vec)
def _fill_float(like, x):
    return float(x)


@_on_floats(load, lambda a, i: _flat(a))
def _load_float(a, i):
    return a[i]


@_on_floats(store, lambda a, i, v: _flat(a))
def _store_float(a, i, v):
    a[i] = v


@_on_floats(select, lambda m, a, b: isinstance(m, types.Boolean))
def _select_float(m, a, b):
    return float(a) if m else float(b)


@_on_floats(sqrt, _float)
def _sqrt_float(v):
    return math.sqrt(v)


@_on_floats(fabs, _float)
def _fabs_float(v):
    return abs(v)


@_on_floats(floor, _float)
def _floor_float(v):
    return np.floor(v)


@_on_floats(not_, lambda m: isinstance(m, types.Boolean))
def _not_float(m):
    return not m


@_on_floats(width, lambda v: v != vec)
def _width_float(v):
    return 1


@_on_floats(lane, lambda v, k: _float(v))
def _lane_float(v, k):
    return v


@_on_floats(put, lambda v, k, x: _float(v))
def _put_float(v, k, x):
    return float(x)


@_on_floats(any_, lambda m: isinstance(m, types.Boolean))
def _any_float(m):
    return m


_typer(fill, lambda like, x: vec if like == vec and _is_scalar(x) else None)
_typer(width, lambda v: types.intp if v == vec else None)


@lower_builtin(fill, VecType, types.Number)
def _fill(context, builder, sig, args):
    return _splat_ir(builder, context.cast(builder, args[1], sig.args[1], types.float64))


@lower_builtin(width, VecType)
def _width(context, builder, sig, args):
    return ir.Constant(ir.IntType(64), W)
