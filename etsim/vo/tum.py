"""TUM trajectory text files (``t tx ty tz qx qy qz qw`` per line), the format ``evo_ape``/``evo_rpe`` read.

Poses are camera-to-world ``T_wc`` (docs/design.md §2); quaternions are Hamilton, scalar last as TUM writes
them (scipy's ``as_quat`` order), with ``qw >= 0``. Numbers are written as the shortest text that reads
back to the same float64, so a round trip loses nothing but the quaternion conversion (~1e-16).
"""

from __future__ import annotations

import math
import os
from pathlib import Path

import numpy as np
from scipy.spatial.transform import Rotation

from etsim.errors import EtsimError
from etsim.files import write_text_atomic
from etsim.vo.checks import as_poses, as_times

HEADER = "# t tx ty tz qx qy qz qw"

#: A quaternion whose norm is further than this from 1 marks a broken row, not rounding in the file.
QUAT_NORM_TOL = 1e-3


def write_tum(path: str | os.PathLike, t: np.ndarray, T_wc: np.ndarray) -> Path:
    """Write timestamps ``t`` (T,) seconds and poses ``T_wc`` (T, 4, 4) to ``path`` atomically; return it.

    Raises :class:`EtsimError` if the poses are not rigid, or ``t`` is not finite and strictly increasing.
    """
    T_wc = as_poses(T_wc, f"{path}: T_wc")
    t = as_times(t, f"{path}: t", T_wc.shape[0])
    q = Rotation.from_matrix(T_wc[:, :3, :3]).as_quat(canonical=True)  # (T, 4) x y z w
    rows = np.column_stack([t, T_wc[:, :3, 3], q]).tolist()
    lines = [HEADER] + [" ".join(repr(v) for v in row) for row in rows]
    return write_text_atomic(path, "\n".join(lines) + "\n")


def _parse_row(where: str, line: str) -> list[float]:
    """The 8 finite numbers of one data line; ``where`` (``file:line``) starts every error."""
    fields = line.split()
    if len(fields) != 8:
        raise EtsimError(f"{where}: expected 8 numbers 't tx ty tz qx qy qz qw', got {len(fields)}: {line!r}")
    try:
        values = [float(f) for f in fields]
    except ValueError:
        raise EtsimError(f"{where}: not a number in {line!r}") from None
    if not all(math.isfinite(v) for v in values):
        raise EtsimError(f"{where}: NaN or inf in {line!r}")
    norm = math.sqrt(sum(v * v for v in values[4:]))
    if abs(norm - 1.0) > QUAT_NORM_TOL:
        raise EtsimError(f"{where}: quaternion (qx qy qz qw) has norm {norm:.6g}, not 1")
    return values


def read_tum(path: str | os.PathLike) -> tuple[np.ndarray, np.ndarray]:
    """Read a TUM file into ``(t (T,) seconds, T_wc (T, 4, 4))``; ``#`` comments and blank lines skipped.

    Raises :class:`EtsimError` naming the file and line for a row that is not 8 finite numbers, has a
    quaternion far from unit norm, or whose timestamp does not increase; and for a file with no rows.
    """
    path = Path(path)
    try:
        text = path.read_text()
    except (OSError, UnicodeDecodeError) as err:
        raise EtsimError(f"{path}: cannot read a TUM trajectory: {err}") from None
    rows: list[list[float]] = []
    for number, line in enumerate(text.splitlines(), start=1):
        stripped = line.strip()
        if not stripped or stripped.startswith("#"):
            continue
        values = _parse_row(f"{path}:{number}", stripped)
        if rows and values[0] <= rows[-1][0]:
            raise EtsimError(
                f"{path}:{number}: timestamp {values[0]!r} is not after the previous row's {rows[-1][0]!r}"
            )
        rows.append(values)
    if not rows:
        raise EtsimError(f"{path}: no poses (expected lines 't tx ty tz qx qy qz qw')")
    data = np.array(rows)
    T_wc = np.tile(np.eye(4), (len(rows), 1, 1))
    T_wc[:, :3, :3] = Rotation.from_quat(data[:, 4:]).as_matrix()
    T_wc[:, :3, 3] = data[:, 1:4]
    return data[:, 0], T_wc
