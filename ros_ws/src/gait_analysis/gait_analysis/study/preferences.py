"""Durable store of 1-5 preference scores (SQLite, WAL journal, synchronous=FULL).

A call that returns has committed its row: a score acknowledged to a client survives the
process being killed. An existing score is never overwritten silently: replacing one needs
``update=True`` and is recorded in the history table.
"""
from __future__ import annotations

import os
import sqlite3
import threading
import time
from dataclasses import dataclass

import pandas as pd

from toe_study.conditions import CONDITIONS, canonical

_SCHEMA = """
CREATE TABLE IF NOT EXISTS preference (
    subject   TEXT NOT NULL,
    condition TEXT NOT NULL,
    score     INTEGER NOT NULL CHECK (score BETWEEN 1 AND 5),
    recorded  REAL NOT NULL,           -- UNIX time [s]
    PRIMARY KEY (subject, condition)
);
CREATE TABLE IF NOT EXISTS preference_history (
    subject   TEXT NOT NULL,
    condition TEXT NOT NULL,
    old_score INTEGER NOT NULL,
    new_score INTEGER NOT NULL,
    changed   REAL NOT NULL
);
"""


class PreferenceError(ValueError):
    """A preference record was refused (bad score, unknown condition, overwrite), or the
    database cannot be used."""


APPLICATION_ID = 0x546F6554            # 'ToeT': marks a ToeTune preference database
MAX_SUBJECT_CHARS = 64
OUR_TABLES = {'preference', 'preference_history'}


@dataclass(frozen=True)
class RecordOutcome:
    replaced: bool
    previous: int | None


class PreferenceStore:
    """Thread-safe SQLite store; one connection guarded by a lock."""

    def __init__(self, path: str):
        self.path = path
        self._lock = threading.Lock()
        try:
            if path != ':memory:':
                if os.path.isdir(path):
                    raise PreferenceError(f'{path} is a directory, not a database file')
                os.makedirs(os.path.dirname(os.path.abspath(path)), exist_ok=True)
            self._db = sqlite3.connect(path, check_same_thread=False, isolation_level=None)
            self._claim()
            self._db.execute('PRAGMA journal_mode=WAL')
            self._db.execute('PRAGMA synchronous=FULL')
            self._db.executescript(_SCHEMA)
        except (sqlite3.Error, OSError) as exc:
            raise PreferenceError(f'preference database {path}: {exc}') from exc

    def _claim(self) -> None:
        """Use only an empty database or one of ours (application_id and tables): another
        program's SQLite file (a bag's .db3, ...) is refused, never modified."""
        app = self._db.execute('PRAGMA application_id').fetchone()[0]
        tables = {r[0] for r in self._db.execute(
            "SELECT name FROM sqlite_master WHERE type='table'")}
        if app == APPLICATION_ID and tables <= OUR_TABLES:
            return
        if app == 0 and not tables:
            self._db.execute(f'PRAGMA application_id={APPLICATION_ID}')
            return
        if app == 0 and tables == OUR_TABLES:          # made before the id existed
            self._db.execute(f'PRAGMA application_id={APPLICATION_ID}')
            return
        self._db.close()
        raise PreferenceError(f'{self.path} is not a ToeTune preference database (tables '
                              f'{sorted(tables)}, application_id {app}); refusing to modify it')

    def close(self) -> None:
        with self._lock:
            self._db.close()

    def record(self, subject: str, condition: str, score: int,
               update: bool = False) -> RecordOutcome:
        """Store a score; raises :class:`PreferenceError` if refused."""
        subject = str(subject).strip()
        if not subject:
            raise PreferenceError('subject must not be empty')
        if len(subject) > MAX_SUBJECT_CHARS or not subject.isprintable():
            raise PreferenceError(f'subject must be at most {MAX_SUBJECT_CHARS} printable '
                                  f'characters (got {len(subject)})')
        try:
            cond = canonical(condition)
        except ValueError as exc:
            raise PreferenceError(str(exc)) from exc
        if isinstance(score, bool) or int(score) != score or not 1 <= int(score) <= 5:
            raise PreferenceError(f'score must be an integer 1..5, got {score!r}')
        score = int(score)
        now = time.time()
        with self._lock:
            self._db.execute('BEGIN IMMEDIATE')
            try:
                row = self._db.execute(
                    'SELECT score FROM preference WHERE subject=? AND condition=?',
                    (subject, cond)).fetchone()
                if row is not None and not update:
                    raise PreferenceError(
                        f'subject {subject!r} already rated condition {cond} with {row[0]}; '
                        'set update=true to replace it')
                if row is None:
                    self._db.execute('INSERT INTO preference VALUES (?, ?, ?, ?)',
                                     (subject, cond, score, now))
                else:
                    self._db.execute('UPDATE preference SET score=?, recorded=? '
                                     'WHERE subject=? AND condition=?', (score, now, subject, cond))
                    self._db.execute('INSERT INTO preference_history VALUES (?, ?, ?, ?, ?)',
                                     (subject, cond, row[0], score, now))
                self._db.execute('COMMIT')
            except BaseException:
                self._db.execute('ROLLBACK')
                raise
        return RecordOutcome(replaced=row is not None, previous=None if row is None else row[0])

    def table(self) -> pd.DataFrame:
        """All scores as a long table: subject, condition, score."""
        with self._lock:
            rows = self._db.execute(
                'SELECT subject, condition, score FROM preference ORDER BY subject, condition'
            ).fetchall()
        return pd.DataFrame(rows, columns=['subject', 'condition', 'score'])

    def history(self) -> list[tuple]:
        with self._lock:
            return self._db.execute('SELECT * FROM preference_history ORDER BY changed').fetchall()

    def import_table(self, prefs: pd.DataFrame, update: bool = False) -> int:
        """Import a long table (subject, condition, score), e.g. the study's survey."""
        n = 0
        for r in prefs.itertuples(index=False):
            self.record(str(r.subject), r.condition, int(r.score), update=update)
            n += 1
        return n

    def complete_subjects(self) -> pd.DataFrame:
        """Scores of the subjects that rated every condition (the balanced part)."""
        return complete_subjects(self.table())


def complete_subjects(table: pd.DataFrame) -> pd.DataFrame:
    """Rows of a long score table whose subject rated every condition."""
    counts = table.groupby('subject').condition.nunique()
    full = counts[counts == len(CONDITIONS)].index
    return table[table.subject.isin(full)].reset_index(drop=True)
