"""The evaluation store: every evaluation committed to SQLite as it finishes.

One row per (problem fingerprint, parameter values, seed) — the *key*, a SHA-256 of the exact
float bits — holding the parameters, objective, simulated curve, summary, wall time, status
(``ok`` / ``failed``) and the error text of a failed run.  Repeated points are served from the
store, and an interrupted study run again with the same settings replays its deterministic
sequence of points from the store, computing only what is missing.

Concurrency: each process opens its own connection (the object pickles as its path); the
database runs in WAL mode with a long busy timeout and every write is one short
``INSERT OR IGNORE`` transaction, so several workers writing at once serialise instead of
corrupting the file, and a key written twice keeps its first row.
"""
from __future__ import annotations

import hashlib
import json
import math
import os
import sqlite3
import time
from dataclasses import dataclass, field

from .._validate import ParameterError

SCHEMA_VERSION = 1
_SCHEMA = """
CREATE TABLE IF NOT EXISTS meta (name TEXT PRIMARY KEY, value TEXT NOT NULL);
CREATE TABLE IF NOT EXISTS problems (fingerprint TEXT PRIMARY KEY, description TEXT NOT NULL);
CREATE TABLE IF NOT EXISTS evaluations (
    key TEXT PRIMARY KEY,
    problem TEXT NOT NULL,
    params TEXT NOT NULL,
    seed INTEGER NOT NULL,
    objective REAL,
    status TEXT NOT NULL,
    error TEXT,
    summary TEXT NOT NULL,
    curve TEXT NOT NULL,
    wall_time_s REAL NOT NULL,
    worker TEXT NOT NULL,
    finished_at REAL NOT NULL
);
CREATE INDEX IF NOT EXISTS evaluations_problem ON evaluations (problem, finished_at);
"""


def evaluation_key(problem: str, values: dict, seed: int) -> str:
    """SHA-256 of the problem fingerprint, the exact bits of every value and the seed."""
    items = ";".join(f"{k}={float(v).hex()}" for k, v in sorted(values.items()))
    return hashlib.sha256(f"{problem}|{items}|{int(seed)}".encode()).hexdigest()


@dataclass
class Record:
    """One evaluation.  ``objective`` is +inf for a failed run, NaN without a target curve; ``source``: ``computed`` (in this
    session) or ``store`` (served from the store)."""
    key: str
    problem: str
    params: dict
    seed: int
    objective: float
    status: str = "ok"
    error: str = ""
    summary: dict = field(default_factory=dict)
    curve: dict = field(default_factory=dict)
    wall_time_s: float = 0.0
    worker: str = ""
    finished_at: float = 0.0
    source: str = "computed"


def _dumps(x) -> str:
    return json.dumps(x, allow_nan=True, default=float)


class Store:
    """An SQLite evaluation store at ``path`` (created with its folder if missing)."""

    def __init__(self, path: str, timeout_s: float = 120.0):
        self.path = os.fspath(path)
        self.timeout_s = float(timeout_s)
        self._con = None
        self._pid = None
        d = os.path.dirname(os.path.abspath(self.path))
        os.makedirs(d, exist_ok=True)
        try:
            con = self._connection()
            with con:
                con.executescript(_SCHEMA)
                con.execute("INSERT OR IGNORE INTO meta VALUES ('schema_version', ?)", (str(SCHEMA_VERSION),))
            v = con.execute("SELECT value FROM meta WHERE name='schema_version'").fetchone()[0]
        except sqlite3.DatabaseError as e:
            raise ParameterError(f"{self.path}: not a dembpm evaluation store ({e})") from None
        if int(v) != SCHEMA_VERSION:
            raise ParameterError(f"{self.path}: store schema {v}, this dembpm reads {SCHEMA_VERSION}")

    # pickles as its path: every process opens its own connection
    def __getstate__(self):
        return {"path": self.path, "timeout_s": self.timeout_s}

    def __setstate__(self, st):
        self.path, self.timeout_s = st["path"], st["timeout_s"]
        self._con, self._pid = None, None

    def _connection(self) -> sqlite3.Connection:
        if self._con is None or self._pid != os.getpid():
            con = sqlite3.connect(self.path, timeout=self.timeout_s, isolation_level=None)
            con.execute("PRAGMA journal_mode=WAL")
            con.execute("PRAGMA synchronous=NORMAL")
            con.execute(f"PRAGMA busy_timeout={int(self.timeout_s * 1000)}")
            self._con, self._pid = con, os.getpid()
        return self._con

    def close(self):
        if self._con is not None and self._pid == os.getpid():
            self._con.close()
        self._con = None

    # ------------------------------------------------------------------ writing
    def _insert(self, sql: str, row: tuple) -> int:
        """One short write transaction; returns the number of rows written."""
        con = self._connection()
        con.execute("BEGIN IMMEDIATE")
        try:
            n = con.execute(sql, row).rowcount
            con.execute("COMMIT")
        except BaseException:
            con.execute("ROLLBACK")
            raise
        return n

    def register(self, fingerprint: str, description: dict):
        self._insert("INSERT OR IGNORE INTO problems VALUES (?, ?)", (fingerprint, _dumps(description)))

    def put(self, rec: Record) -> bool:
        """Commit ``rec`` unless its key is stored already; True when this call wrote it."""
        obj = None if math.isnan(rec.objective) else float(rec.objective)      # NaN: NULL (no target)
        row = (rec.key, rec.problem, _dumps(rec.params), int(rec.seed), obj, rec.status, rec.error,
               _dumps(rec.summary), _dumps(rec.curve), float(rec.wall_time_s), rec.worker,
               rec.finished_at or time.time())
        return self._insert("INSERT OR IGNORE INTO evaluations VALUES (?,?,?,?,?,?,?,?,?,?,?,?)", row) == 1

    # ------------------------------------------------------------------ reading
    @staticmethod
    def _record(r) -> Record:
        return Record(key=r[0], problem=r[1], params=json.loads(r[2]), seed=r[3],
                      objective=math.nan if r[4] is None else float(r[4]), status=r[5], error=r[6] or "",
                      summary=json.loads(r[7]), curve=json.loads(r[8]), wall_time_s=r[9], worker=r[10],
                      finished_at=r[11], source="store")

    def get(self, key: str) -> Record | None:
        r = self._connection().execute("SELECT * FROM evaluations WHERE key=?", (key,)).fetchone()
        return None if r is None else self._record(r)

    def get_many(self, keys) -> dict:
        keys = list(dict.fromkeys(keys))
        out = {}
        con = self._connection()
        for k0 in range(0, len(keys), 500):
            some = keys[k0:k0 + 500]                   # (SQLite's limit on bound parameters)
            q = f"SELECT * FROM evaluations WHERE key IN ({','.join('?' * len(some))})"
            for r in con.execute(q, some):
                out[r[0]] = self._record(r)
        return out

    def records(self, problem: str | None = None) -> list:
        """All records (of one problem), oldest first."""
        con = self._connection()
        if problem is None:
            rows = con.execute("SELECT * FROM evaluations ORDER BY finished_at, key")
        else:
            rows = con.execute("SELECT * FROM evaluations WHERE problem=? ORDER BY finished_at, key", (problem,))
        return [self._record(r) for r in rows]

    def count(self, problem: str | None = None) -> int:
        con = self._connection()
        if problem is None:
            return con.execute("SELECT COUNT(*) FROM evaluations").fetchone()[0]
        return con.execute("SELECT COUNT(*) FROM evaluations WHERE problem=?", (problem,)).fetchone()[0]

    def integrity(self) -> str:
        return self._connection().execute("PRAGMA integrity_check").fetchone()[0]
