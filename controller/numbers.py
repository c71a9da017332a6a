"""Controller room: RAPID's number range — the one bound every entry of a number checks against (the parser's
literals, StrToVal and RWS values, signals, CFG values, frames, the interpreter's arithmetic). It imports
nothing, so that the transports, the parser and the controller can all take it without an import circle."""

#: RAPID's num is a 32-bit float: its largest magnitude [assumed from the manual's num]; a value beyond it (or not
#: finite) does not convert
NUM_MAX = 3.4028234663852886e38


def in_num_range(v: float) -> bool:
    """Finite and within RAPID's num range (NaN and the infinities fail both comparisons)."""
    return -NUM_MAX <= v <= NUM_MAX
