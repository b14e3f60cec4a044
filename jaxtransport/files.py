"""Files: atomic writes (a crash never leaves a half-written result) and
fresh output directories (a finished result is never overwritten unasked)."""

from __future__ import annotations

import hashlib
import io
import json
import os

import numpy as np

from jaxtransport.config import ConfigError


def atomic_write(path: str, data: bytes) -> None:
    """Write ``data`` to ``path`` through a temporary file and a rename."""
    tmp = f"{path}.tmp-{os.getpid()}"
    with open(tmp, "wb") as f:
        f.write(data)
        f.flush()
        os.fsync(f.fileno())
    os.replace(tmp, path)


def npy_bytes(a: np.ndarray) -> bytes:
    buf = io.BytesIO()
    np.save(buf, a)
    return buf.getvalue()


def npz_bytes(**arrays) -> bytes:
    buf = io.BytesIO()
    np.savez(buf, **arrays)
    return buf.getvalue()


def write_json(path: str, obj) -> None:
    atomic_write(path, (json.dumps(obj, indent=2) + "\n").encode())


def write_csv(path: str, header: list[str], rows: list[list]) -> None:
    """A CSV file (atomic): floats to 6 significant digits, a field with a
    comma or a quote quoted (an object spec such as ``box:0.3,0.06``)."""
    import csv
    import io

    def fmt(v):
        return f"{v:.6g}" if isinstance(v, float) else str(v)

    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(header)
    w.writerows([fmt(v) for v in row] for row in rows)
    atomic_write(path, buf.getvalue().encode())


def read_json(path: str):
    """Load a JSON result; a missing or corrupt file is a ConfigError."""
    try:
        with open(path) as f:
            return json.load(f)
    except FileNotFoundError:
        raise ConfigError(f"{path} does not exist") from None
    except (json.JSONDecodeError, UnicodeDecodeError) as e:
        raise ConfigError(f"{path} is corrupt: {e}") from None


def check_settings(saved, settings: dict, what: str, remedy: str) -> None:
    """Refuse to continue ``what`` (a saved, possibly interrupted result) when
    it was made with other ``settings``: a ConfigError naming the keys that
    differ and ``remedy``. ``saved`` is the dict the result stored its
    settings in (anything else is refused as not such a result)."""
    if not isinstance(saved, dict):
        raise ConfigError(f"{what} is not a result of this kind; {remedy}")
    differ = [f"{k} {saved.get(k)!r} there, {v!r} here" for k, v in settings.items() if saved.get(k) != v]
    if differ:
        raise ConfigError(f"{what} holds a result with other settings ({'; '.join(differ)}); {remedy}")


def load_npy(path: str) -> np.ndarray:
    """Load a saved array (no pickles); a corrupt file is a ConfigError."""
    try:
        return np.load(path, allow_pickle=False)
    except FileNotFoundError:
        raise ConfigError(f"{path} does not exist") from None
    except Exception as e:  # numpy raises several types for a bad file
        raise ConfigError(f"{path} is corrupt: {e}") from None


def read_genotype_file(path: str) -> tuple[np.ndarray, dict]:
    """``(genes as float32, the JSON's fields)`` of a genotype file: a .npy
    array, or a .json dict with a ``genotype`` list (or ``genotypes``, K
    lists), whose other fields (provenance, world, generation) come back as
    read ({} for a .npy). The genes' shape and range are the caller's to
    check (one genotype or K; :func:`jaxtransport.ctrnn.check_genotype`)."""
    if path.endswith(".json"):
        fields = read_json(path)
        if not isinstance(fields, dict) or not ("genotype" in fields or "genotypes" in fields):
            raise ConfigError(f"{path} has no 'genotype' entry")
        genes = fields["genotypes"] if "genotypes" in fields else fields["genotype"]
    elif path.endswith(".npy"):
        fields, genes = {}, load_npy(path)
    else:
        raise ConfigError(f"{path}: expected a .npy or a .json genotype file")
    try:
        genes = np.asarray(genes, np.float32)
    except (TypeError, ValueError):
        raise ConfigError(f"{path}: the genotypes are not an array of numbers") from None
    check_stated_digest(fields, genes, path)
    return genes, fields


def genotype_digest(genes) -> str:
    """SHA-256 (hex) of a genotype's genes as float32: recorded with every
    evaluation and behaviour result (``genotype_sha256``), so that a result
    is matched to its genotype by content, wherever the file was moved."""
    return hashlib.sha256(np.ascontiguousarray(np.asarray(genes, np.float32)).tobytes()).hexdigest()


def check_stated_digest(fields: dict, genes, where: str) -> None:
    """A shipped file (``results.ship_genotype``) states its genes' digest:
    a damaged or hand-edited file is refused rather than run as the
    genotype its samples were measured on (files without one pass)."""
    if "genotype_sha256" in fields and fields["genotype_sha256"] != genotype_digest(genes):
        raise ConfigError(f"{where}: its genes do not match its genotype_sha256 (a damaged or edited file)")


def fresh_dir(base: str, marker: str) -> str:
    """``base``, or ``base-1``, ``base-2``... : the first that holds no ``marker`` file."""
    path, i = base, 1
    while os.path.exists(os.path.join(path, marker)):
        path, i = f"{base}-{i}", i + 1
    return path


def prepare_out(path: str, marker: str, overwrite: bool) -> None:
    """Create output directory ``path``; refuse if it holds a finished result
    (its ``marker`` file) unless ``overwrite``."""
    if os.path.exists(os.path.join(path, marker)) and not overwrite:
        raise ConfigError(f"{path} already holds a result ({marker}); pass --overwrite or another --out")
    if os.path.exists(path) and not os.path.isdir(path):
        raise ConfigError(f"{path} exists and is not a directory")
    os.makedirs(path, exist_ok=True)
