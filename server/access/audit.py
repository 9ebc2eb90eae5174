"""The audit log: every command, appended as one JSON line (time, who, robot, what, result)."""

from __future__ import annotations

import json
import threading
import time
from pathlib import Path
from typing import Any


class AuditLog:
    def __init__(self, path: Path) -> None:
        self.path = path
        self._lock = threading.Lock()

    def append(
        self, who: str, robot: str, what: str, ok: bool, detail: str = "", payload: Any = None, via: str = ""
    ) -> None:
        now = time.time()  # one reading: seconds and milliseconds of the same instant
        entry = {
            "time": time.strftime("%Y-%m-%dT%H:%M:%S", time.gmtime(now)) + f".{int(now * 1000) % 1000:03d}Z",
            "who": who,
            "via": via,
            "robot": robot,
            "what": what,
            "payload": payload,
            "ok": ok,
            "result": "ok" if ok else detail,
        }
        if ok and detail:  # what a success adds (a takeover: from whom)
            entry["detail"] = detail
        line = json.dumps(entry, separators=(",", ":"), default=str)
        with self._lock, self.path.open("ab+") as f:
            if f.seek(0, 2) > 0:
                f.seek(-1, 2)
                if f.read(1) != b"\n":  # a torn last line (a crash mid-write): start a fresh one
                    line = "\n" + line
            f.write((line + "\n").encode("utf-8"))

    def tail(self, n: int = 50) -> list[dict[str, Any]]:
        try:
            lines = self.path.read_text(errors="replace").splitlines()[-n:]
        except FileNotFoundError:
            return []
        out = []
        for x in lines:
            try:
                out.append(json.loads(x))
            except ValueError:
                continue  # a torn line: the file keeps it, the tail shows the whole entries
        return out
