# SPDX-License-Identifier: BSD-3-Clause
"""Where a demonstration's frames come from: the folders :func:`open_demo` accepts.

- a recording folder as ``catmanip generate`` (or a RealSense recorder) writes it: ``camera.json``,
  ``color/000000.png``, ``depth/000000.png`` (see :mod:`catmanip.io.recording`).

Every kind gives the same thing per frame: what :func:`catmanip.perception.observe_scene` takes (an
:class:`~catmanip.io.RGBDFrame` or an organized :class:`~catmanip.io.PointCloud`) with its colours. Only
colour, depth and intrinsics are read: never ``truth.json`` nor ``masks/``.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from catmanip.exceptions import CatmanipError, LabellingError
from catmanip.io.images import RGBDFrame
from catmanip.io.pcd import PointCloud
from catmanip.io.recording import Recording, open_recording


@dataclass(frozen=True)
class DemoSource:
    """A demonstration's frames.

    Attributes:
        path: The demo's folder.
        kind: ``"recording"`` (camera.json + color/ + depth/).
        num_frames: Number of frames.
        recording: The :class:`~catmanip.io.Recording` for ``"recording"`` folders (evaluation reads its
            truth through it), else None.
    """

    path: Path
    kind: str
    num_frames: int
    recording: Recording | None = None

    @property
    def name(self) -> str:
        return self.path.name

    def read(self, index: int) -> RGBDFrame | PointCloud:
        """Frame ``index``.

        Raises:
            LabellingError: a missing or unreadable frame (names the demo, the frame and the reason).
        """
        try:
            if self.recording is not None:
                return self.recording.frame(index)
        except CatmanipError as err:
            raise LabellingError(f"demo '{self.name}', frame {index}: unreadable frame ({err})") from None
        raise LabellingError(f"demo '{self.name}': unknown source kind {self.kind!r}")


def open_demo(path: str | Path) -> DemoSource:
    """Opens a demonstration folder (see the module docstring for the kinds accepted).

    Raises:
        LabellingError: the folder does not exist or is not a demonstration of any accepted kind.
    """
    path = Path(path)
    if not path.is_dir():
        raise LabellingError(f"demo '{path}': no such folder")
    try:
        rec = open_recording(path)
    except CatmanipError as err:
        raise LabellingError(
            f"demo '{path}': not a demonstration folder (expected camera.json with color/ and depth/ "
            f"frames): {err}"
        ) from None
    return DemoSource(path=path, kind="recording", num_frames=rec.num_frames, recording=rec)
