"""gpr_preproc: raw GPR traces to filtered, overlapping B-scan pairs (batch and streaming alike).

The core (everything outside ``ros/``) is pure numpy/scipy/PyWavelets and imports no rclpy.
"""

from gpr_preproc.bscan import BScanPair, make_pairs, preprocess_traces, window_stamp_ns
from gpr_preproc.chain import lookahead_s, lookahead_traces
from gpr_preproc.config import PreprocConfig
from gpr_preproc.errors import MalformedTraceError, PreprocError
from gpr_preproc.stream import StreamingPreprocessor

__all__ = [
    "BScanPair",
    "MalformedTraceError",
    "PreprocConfig",
    "PreprocError",
    "StreamingPreprocessor",
    "lookahead_s",
    "lookahead_traces",
    "make_pairs",
    "preprocess_traces",
    "window_stamp_ns",
]
