"""The cell store: results/NAME/cells/<hash>/, one folder per finished cell.

A cell is finished only when it verifies (`check`): its cell.json parses, names its own hash and
lists under "files" every other file of the cell with its size and sha256, and those files are
there and match. The store writes that list itself when it commits a cell, from the very bytes
it writes, so a worker cannot get it wrong.

A commit writes the cell's files into a hidden temporary folder beside it, each file fsynced, and
then renames the folder into place: `cells/<hash>/` appears whole or not at all, and a kill at
any moment loses only the cell being committed. A write that fails (a full disk, a read-only
folder) leaves the store as it was and raises WriteError naming the cell. Leftover temporary
folders (and a killed sweep's progress reports, cells/.progress-XXXX/) are cleaned on the next
run; a --rerun's old cell caught between its two renames is put back first.

A cell that does not verify is never reused: `prepare` moves it aside to
cells/.damaged/<hash>-<UTC time>/ (never deleted) and the sweep computes it again.

A legacy cell (written before cell.json listed its files) is finished when its cell.json parses
and names its hash and it holds the files a cell of its kind writes (evals.csv; for a train cell
also returns.csv and agents/seed<K>.npz per seed, each a whole zip archive). `record_manifest`
then lists its files as they are, the one way a cell gains a list after it was written.
"""

from __future__ import annotations

import hashlib
import json
import os
import shutil
import tempfile
import time
import zipfile
from dataclasses import dataclass
from pathlib import Path, PurePosixPath

from jaxlander.io import WriteError, atomic_write_bytes, fsync_dir, json_text
from jaxlander.sweep.run import CELL_FILE
from jaxlander.sweep.schema import FIXED_AGENTS

MANIFEST_KEY = "files"  # cell.json: {relative path: {"bytes": size, "sha256": hex digest}}
DAMAGED_DIR = ".damaged"
TMP_PREFIX = ".tmp-"  # a commit in progress (or killed): cells/.tmp-<hash>-XXXX/
OLD_PREFIX = ".tmp-old-"  # a --rerun's previous cell, between its two renames
PROGRESS_PREFIX = ".progress-"  # a running sweep's progress reports (run.ProgressFile)


def file_entry(data: bytes) -> dict:
    return {"bytes": len(data), "sha256": hashlib.sha256(data).hexdigest()}


def manifest(files: dict[str, bytes]) -> dict:
    """The file list cell.json holds: every file of the cell but cell.json itself."""
    return {rel: file_entry(data) for rel, data in sorted(files.items()) if rel != CELL_FILE}


def with_manifest(files: dict[str, bytes]) -> dict[str, bytes]:
    """FILES with their list written into cell.json (any list it had is replaced)."""
    record = json.loads(files[CELL_FILE])
    record[MANIFEST_KEY] = manifest(files)
    return {**files, CELL_FILE: json_text(record).encode("utf-8")}


@dataclass(frozen=True)
class Check:
    """What a cell folder holds. state: finished (it verifies), legacy (no file list, but the
    files of its kind are whole), absent (no folder), damaged (`reason` says why)."""

    state: str
    reason: str = ""

    @property
    def usable(self) -> bool:
        return self.state in ("finished", "legacy")


def expected_files(record: dict) -> set[str]:
    """The files every cell of this record's kind writes besides cell.json (sweep/run.py)."""
    files = {"evals.csv"}
    if record.get("kind") == "train":
        files.add("returns.csv")
        if record.get("algorithm") not in FIXED_AGENTS:  # a controller saves no agent
            files |= {f"agents/seed{s}.npz" for s in record.get("seeds", ())}
    return files


def _safe(rel: str) -> bool:
    p = PurePosixPath(rel)
    return bool(rel) and not p.is_absolute() and ".." not in p.parts and rel != CELL_FILE


def _read_record(base: Path, cell_hash: str) -> tuple[dict | None, str]:
    try:
        record = json.loads((base / CELL_FILE).read_text(encoding="utf-8"))
    except FileNotFoundError:
        return None, f"no {CELL_FILE}"
    except (OSError, UnicodeDecodeError, ValueError) as exc:
        return None, f"{CELL_FILE} does not parse ({exc})"
    if not isinstance(record, dict):
        return None, f"{CELL_FILE} is not a JSON object"
    if record.get("hash") != cell_hash:
        return None, f"{CELL_FILE} names hash {record.get('hash')!r}, not its folder's"
    return record, ""


def check_cell(base: Path, cell_hash: str) -> Check:
    """Verify the cell folder BASE (named CELL_HASH); reads every file once."""
    if not base.is_dir():
        return Check("absent")
    record, why = _read_record(base, cell_hash)
    if record is None:
        return Check("damaged", why)
    listed = record.get(MANIFEST_KEY)
    if listed is None:
        return _check_legacy(base, record)
    if not isinstance(listed, dict) or not all(
        _safe(k) and isinstance(v, dict) for k, v in listed.items()
    ):
        return Check("damaged", f"{CELL_FILE}'s file list is malformed")
    missing = sorted(expected_files(record) - set(listed))
    if missing:
        return Check("damaged", f"{CELL_FILE} does not list {', '.join(missing)}")
    for rel, want in listed.items():
        try:
            data = (base / rel).read_bytes()
        except FileNotFoundError:
            return Check("damaged", f"{rel} is missing")
        except OSError as exc:
            return Check("damaged", f"{rel} cannot be read ({exc.strerror})")
        got = file_entry(data)
        if got["bytes"] != want.get("bytes"):
            return Check(
                "damaged", f"{rel} has {got['bytes']} bytes, {CELL_FILE} lists {want.get('bytes')}"
            )
        if got["sha256"] != want.get("sha256"):
            return Check("damaged", f"{rel} does not match its sha256 in {CELL_FILE}")
    return Check("finished")


def _check_legacy(base: Path, record: dict) -> Check:
    for rel in sorted(expected_files(record)):
        path = base / rel
        if not path.is_file():
            return Check("damaged", f"{rel} is missing")
        if rel.endswith(".npz"):
            try:
                with zipfile.ZipFile(path) as z:
                    bad = z.testzip()
            except (OSError, zipfile.BadZipFile, EOFError) as exc:
                return Check("damaged", f"{rel} is not a whole .npz archive ({exc})")
            if bad is not None:
                return Check("damaged", f"{rel} is corrupt (member {bad} fails its CRC)")
    return Check("legacy")


def _utc_stamp() -> str:
    return time.strftime("%Y%m%dT%H%M%SZ", time.gmtime())


class CellStore:
    def __init__(self, root):
        self.root = Path(root)  # results/NAME/cells
        # Each cell is verified once per store object (one run, which holds the folder's lock)
        # and checked again after this object changes it.
        self._checks: dict[str, Check] = {}

    def path(self, cell_hash: str) -> Path:
        return self.root / cell_hash

    def check(self, cell_hash: str) -> Check:
        if cell_hash not in self._checks:
            self._checks[cell_hash] = check_cell(self.path(cell_hash), cell_hash)
        return self._checks[cell_hash]

    def done(self, cell_hash: str) -> bool:
        """Finished: the cell verifies (or is a whole legacy cell)."""
        return self.check(cell_hash).usable

    def record(self, cell_hash: str) -> dict:
        return json.loads((self.path(cell_hash) / CELL_FILE).read_text(encoding="utf-8"))

    def prepare(self, cell_hash: str, label: str, log, then: str = "computing it again") -> Check:
        """Before a run uses this (its own) store: a damaged cell is set aside, saying so (and
        THEN, what happens next) on one line; a legacy one gets its file list. The cell's Check
        as it was found."""
        found = self.check(cell_hash)
        if found.state == "damaged":
            moved = self.set_aside(cell_hash)
            log(f"damaged cell {label} ({cell_hash}): {found.reason}; moved to {moved}, {then}")
        elif found.state == "legacy":
            self.record_manifest(cell_hash)
        return found

    def set_aside(self, cell_hash: str) -> Path:
        """Move the cell folder to cells/.damaged/<hash>-<UTC time>[-k]/; its new path."""
        aside = self.root / DAMAGED_DIR
        try:
            aside.mkdir(exist_ok=True)
            target = aside / f"{cell_hash}-{_utc_stamp()}"
            k = 1
            while target.exists():
                target, k = aside / f"{cell_hash}-{_utc_stamp()}-{k}", k + 1
            os.replace(self.path(cell_hash), target)
            fsync_dir(self.root)
        except OSError as exc:
            raise WriteError(
                self.path(cell_hash), exc, "could not move the damaged cell aside"
            ) from exc
        self._checks.pop(cell_hash, None)
        return target

    def record_manifest(self, cell_hash: str) -> Path:
        """Write the file list of a legacy cell into its cell.json (its files as they are now,
        the rest of cell.json unchanged), atomically."""
        base = self.path(cell_hash)
        files = {
            str(p.relative_to(base).as_posix()): p.read_bytes()
            for p in sorted(base.rglob("*"))
            if p.is_file()
        }
        path = atomic_write_bytes(base / CELL_FILE, with_manifest(files)[CELL_FILE])
        self._checks.pop(cell_hash, None)
        return path

    def clean_temporaries(self) -> None:
        """Remove what killed commits left; put back a --rerun's old cell caught mid-swap."""
        if not self.root.is_dir():
            return
        for old in sorted(self.root.glob(f"{OLD_PREFIX}*")):
            cell_hash = old.name[len(OLD_PREFIX) :].rsplit("-", 1)[0]
            if (old / "cell").is_dir() and not self.path(cell_hash).exists():
                os.replace(old / "cell", self.path(cell_hash))
        for p in [*self.root.glob(f"{TMP_PREFIX}*"), *self.root.glob(f"{PROGRESS_PREFIX}*")]:
            shutil.rmtree(p, ignore_errors=True)
        self._checks.clear()

    def progress_folder(self) -> Path:
        """A new hidden folder for the running cells' progress reports (the caller removes it)."""
        try:
            self.root.mkdir(parents=True, exist_ok=True)
            return Path(tempfile.mkdtemp(dir=self.root, prefix=PROGRESS_PREFIX))
        except OSError as exc:
            raise WriteError(self.root, exc) from exc

    def commit(self, cell_hash: str, files: dict[str, bytes]) -> Path:
        """Write all files of a cell with their list in cell.json, then rename the folder into
        place (replacing an old one). WriteError, the store unchanged, if it cannot."""
        files = with_manifest(files)
        final = self.path(cell_hash)
        self._checks.pop(cell_hash, None)
        tmp = None
        try:
            self.root.mkdir(parents=True, exist_ok=True)
            tmp = Path(tempfile.mkdtemp(dir=self.root, prefix=f"{TMP_PREFIX}{cell_hash}-"))
            for rel, data in sorted(files.items(), key=lambda kv: kv[0] == CELL_FILE):
                atomic_write_bytes(tmp / rel, data)
            if final.exists():  # --rerun: move the old one aside, then swap
                self._swap(final, tmp, cell_hash)
            else:
                os.replace(tmp, final)
            fsync_dir(self.root)
        except OSError as exc:
            cause = exc.cause if isinstance(exc, WriteError) else exc
            raise WriteError(
                final,
                cause,
                "the cells finished before it are kept; run the same "
                "command again once the folder can be written",
            ) from exc
        finally:
            if tmp is not None and tmp.exists():
                shutil.rmtree(tmp, ignore_errors=True)
        self._checks[cell_hash] = Check("finished")  # just written from these very bytes
        return final

    def _swap(self, final: Path, tmp: Path, cell_hash: str) -> None:
        old = Path(tempfile.mkdtemp(dir=self.root, prefix=f"{OLD_PREFIX}{cell_hash}-"))
        os.replace(final, old / "cell")
        try:
            os.replace(tmp, final)
        except OSError:
            os.replace(old / "cell", final)  # the previous cell back in place
            raise
        finally:
            shutil.rmtree(old, ignore_errors=True)

    def files(self, cell_hash: str) -> dict[str, bytes]:
        """cell.json and the files it lists (every file of a legacy cell)."""
        base = self.path(cell_hash)
        record = self.record(cell_hash)
        names = (
            [CELL_FILE, *record[MANIFEST_KEY]]
            if MANIFEST_KEY in record
            else [str(p.relative_to(base).as_posix()) for p in base.rglob("*") if p.is_file()]
        )
        return {rel: (base / rel).read_bytes() for rel in names}

    def agent_files(self, cell_hash: str) -> dict[str, bytes]:
        """{seed: agent file bytes} of a finished train cell."""
        agents = self.path(cell_hash) / "agents"
        return {
            p.stem.removeprefix("seed"): p.read_bytes() for p in sorted(agents.glob("seed*.npz"))
        }


def find_elsewhere(stores: list[CellStore], cell_hash: str, log=None) -> CellStore | None:
    """A store (another sweep's) that holds this cell finished; one that holds it damaged is
    passed over, saying so on one line (it is not ours to move aside)."""
    for store in stores:
        found = store.check(cell_hash)
        if found.usable:
            return store
        if found.state == "damaged" and log is not None:
            log(f"not reusing cell {cell_hash} from {store.root}: damaged: {found.reason}")
    return None


def project_stores(results_root: Path, names, exclude=()) -> list[CellStore]:
    """The cell stores RESULTS_ROOT/NAME/cells of the sweeps this project ships (NAMES), less
    EXCLUDE: the only places, besides a sweep's own store, whose cells a sweep reuses. Other
    folders beside them (a user's /tmp/b) are not searched."""
    skip = {Path(p).resolve() for p in exclude}
    stores = []
    for name in names:
        root = Path(results_root) / name / "cells"
        if root.is_dir() and root.resolve() not in skip:
            stores.append(CellStore(root))
    return stores
