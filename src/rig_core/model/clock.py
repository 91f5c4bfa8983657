"""A monotonic nanosecond clock callable from numba kernels (for sampled phase timing).

Inside compiled code it calls libc ``clock_gettime(CLOCK_MONOTONIC)`` through an LLVM
declaration (the same clock as ``time.perf_counter_ns`` on Linux, about 30 ns per read), so the
kernels stay cacheable. With ``NUMBA_DISABLE_JIT=1`` it is ``time.perf_counter_ns``.
"""

from __future__ import annotations

import time
from typing import Any

from numba import config as _nb_config

if _nb_config.DISABLE_JIT:

    def mono_ns() -> int:
        """Monotonic clock [ns]."""
        return time.perf_counter_ns()

else:
    from llvmlite import ir  # type: ignore[import-untyped]
    from numba import types
    from numba.core import cgutils
    from numba.extending import intrinsic

    @intrinsic
    def _mono_ns_intrinsic(typingctx: Any) -> Any:
        sig = types.int64()

        def codegen(context: Any, builder: Any, signature: Any, args: Any) -> Any:
            i64 = ir.IntType(64)
            i32 = ir.IntType(32)
            ts_t = ir.LiteralStructType([i64, i64])
            fnty = ir.FunctionType(i32, [i32, ts_t.as_pointer()])
            fn = cgutils.get_or_insert_function(builder.module, fnty, "clock_gettime")
            ts = cgutils.alloca_once(builder, ts_t)
            builder.call(fn, [ir.Constant(i32, 1), ts])  # 1 = CLOCK_MONOTONIC on Linux
            zero = ir.Constant(i32, 0)
            sec = builder.load(builder.gep(ts, [zero, zero]))
            nsec = builder.load(builder.gep(ts, [zero, ir.Constant(i32, 1)]))
            return builder.add(builder.mul(sec, ir.Constant(i64, 1_000_000_000)), nsec)

        return sig, codegen

    mono_ns = _mono_ns_intrinsic
