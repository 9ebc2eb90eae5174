"""Gaps in a key's ``seq``: what a recorder (or a reader) missed."""

from __future__ import annotations

from dataclasses import dataclass, field

MAX_LISTED = 20
"""Gaps listed one by one per key (all of them are counted)."""


@dataclass
class SeqTrack:
    """The ``seq`` numbers of one key, in arrival order.

    A gap is a run of missing numbers (``seq`` jumped by more than one); ``seq`` going back (the robot
    restarted, or a commander began a new stream at 0) is a restart, not a gap."""

    count: int = 0
    """Messages on the key (with or without a seq)."""
    first: int | None = None
    last: int | None = None
    missing: int = 0
    """Sequence numbers never seen, summed over every gap."""
    gaps: list[tuple[int, int]] = field(default_factory=list)
    """(last seen, next seen) of the first :data:`MAX_LISTED` gaps."""
    n_gaps: int = 0
    restarts: int = 0

    def add(self, seq: object) -> None:
        self.count += 1
        if not isinstance(seq, int) or isinstance(seq, bool):
            return
        last = self.last
        if last is None:
            self.first = seq
        elif seq > last + 1:
            self.missing += seq - last - 1
            self.n_gaps += 1
            if len(self.gaps) < MAX_LISTED:
                self.gaps.append((last, seq))
        elif seq <= last:
            self.restarts += 1
        self.last = seq

    def describe_gaps(self) -> str:
        """``3 missing in 2 gaps (after 10 came 12; after 40 came 43)``; empty when none."""
        if not self.missing:
            return ""
        listed = "; ".join(f"after {a} came {b}" for a, b in self.gaps)
        more = f"; {self.n_gaps - len(self.gaps)} more" if self.n_gaps > len(self.gaps) else ""
        plural = "s" if self.n_gaps != 1 else ""
        return f"{self.missing} missing in {self.n_gaps} gap{plural} ({listed}{more})"
