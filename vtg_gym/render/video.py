"""MP4 files from RGB frames, with OpenCV (extra ``video``: ``pip install "vtg_gym[video]"``).

The codec is the first of ``CODECS`` that this OpenCV wheel can write (H.264 where the wheel ships
it, else MPEG-4 part 2 ``mp4v``, which every ``opencv-python-headless`` wheel writes), found once at
run time by writing a tiny file. Frames are written as they come (constant memory), into a temporary
file that becomes ``path`` only when the writer closes without an error.
"""

from __future__ import annotations

import os
import tempfile
from functools import lru_cache
from pathlib import Path

import numpy as np

CODECS = ("avc1", "mp4v")  #: tried in this order


def require_cv2():
    """The ``cv2`` module (OpenCV), or ImportError naming the ``video`` extra."""
    try:
        import cv2
    except ImportError as e:
        raise ImportError('writing MP4 needs OpenCV: pip install "vtg_gym[video]"') from e
    return cv2


@lru_cache(maxsize=1)
def mp4_codec() -> str:
    """The first codec of ``CODECS`` that writes a readable MP4 here; RuntimeError if none does."""
    cv2 = require_cv2()
    with tempfile.TemporaryDirectory() as d:
        for codec in CODECS:
            path = os.path.join(d, f"probe_{codec}.mp4")
            w = cv2.VideoWriter(path, cv2.VideoWriter_fourcc(*codec), 15.0, (16, 16))
            if not w.isOpened():
                continue
            w.write(np.zeros((16, 16, 3), np.uint8))
            w.release()
            if os.path.getsize(path) > 0:
                return codec
    raise RuntimeError(f"this OpenCV build writes none of the MP4 codecs {list(CODECS)}")


class Mp4Writer:
    """``with Mp4Writer(path, fps) as w: w.write(rgb)`` for HxWx3 uint8 frames of one size. MP4 codecs
    need an even width and height: an odd one is padded with one column or row (its edge repeated)."""

    def __init__(self, path: str | Path, fps: float):
        self.path = Path(path)
        self.fps = float(fps)
        self.frames = 0
        self.size: tuple[int, int] | None = None  # (width, height)
        self._tmp = self.path.with_name(f".{self.path.stem}.{os.getpid()}.tmp.mp4")
        self._writer = None

    def write(self, rgb: np.ndarray) -> None:
        cv2 = require_cv2()
        rgb = np.asarray(rgb)
        if rgb.ndim != 3 or rgb.shape[2] != 3 or rgb.dtype != np.uint8:
            raise ValueError(f"a frame must be HxWx3 uint8, got {rgb.shape} {rgb.dtype}")
        if rgb.shape[0] % 2 or rgb.shape[1] % 2:
            rgb = np.pad(rgb, ((0, rgb.shape[0] % 2), (0, rgb.shape[1] % 2), (0, 0)), mode="edge")
        size = (rgb.shape[1], rgb.shape[0])
        if self._writer is None:
            self.path.parent.mkdir(parents=True, exist_ok=True)
            self.size = size
            self._writer = cv2.VideoWriter(str(self._tmp), cv2.VideoWriter_fourcc(*mp4_codec()), self.fps, size)
            if not self._writer.isOpened():
                raise OSError(f"OpenCV cannot write {self._tmp}")
        elif size != self.size:
            raise ValueError(f"frame size {size} differs from the video's {self.size}")
        self._writer.write(np.ascontiguousarray(rgb[:, :, ::-1]))  # OpenCV wants BGR
        self.frames += 1

    def close(self, keep: bool = True) -> Path | None:
        """Finish the file; ``keep=False`` (or no frame written) removes it. Returns the path kept."""
        if self._writer is not None:
            self._writer.release()
            self._writer = None
        if keep and self.frames and self._tmp.exists():
            os.replace(self._tmp, self.path)
            return self.path
        self._tmp.unlink(missing_ok=True)
        return None

    def __enter__(self) -> Mp4Writer:
        return self

    def __exit__(self, exc_type, exc, tb) -> None:
        self.close(keep=exc_type is None)


def read_mp4(path: str | Path) -> tuple[int, tuple[int, int]]:
    """(frame count, (width, height)) of an MP4, by decoding every frame with OpenCV."""
    cv2 = require_cv2()
    cap = cv2.VideoCapture(str(path))
    n, size = 0, (0, 0)
    while True:
        ok, frame = cap.read()
        if not ok:
            break
        n, size = n + 1, (frame.shape[1], frame.shape[0])
    cap.release()
    return n, size
