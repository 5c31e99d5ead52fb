"""Video and photo folders in, grey frames with time stamps out; RGB frames in, H.264 video out (PyAV, whose
wheel bundles FFmpeg: nothing to install by hand).

Bad input is one :class:`~pdm.ConfigError` line naming the file: unreadable or empty, a codec the installed
decoder cannot read, a photo folder without times (``times.csv``: ``file,t [s]``, else every photo's EXIF
DateTimeOriginal with SubSecTimeOriginal, read by Pillow).
"""

from __future__ import annotations

import csv
from collections.abc import Iterator
from pathlib import Path
from typing import NamedTuple

import numpy as np

from ..core.errors import ConfigError
from ..core.units import parse_quantity
from .files import mark_own, read_text, temp_name

__all__ = ["PHOTO_SUFFIXES", "VideoInfo", "probe", "read_frames", "write_video"]

PHOTO_SUFFIXES = (".png", ".jpg", ".jpeg", ".bmp", ".tif", ".tiff")
MAX_FRAMES = 200_000


class VideoInfo(NamedTuple):
    """``width``, ``height`` [px], ``frames`` (count; an estimate for streams that do not store it), ``fps``."""

    width: int
    height: int
    frames: int
    fps: float


def _open(path: Path):
    import av

    try:
        c = av.open(str(path))
    except (av.error.FFmpegError, OSError, UnicodeDecodeError) as e:
        raise ConfigError(path.name, str(path), f"is not a readable video ({type(e).__name__})") from None
    if not c.streams.video:
        c.close()
        raise ConfigError(path.name, str(path), "has no video stream")
    return c


def _by_time(photos: list[Path], ts: list[float], where: str) -> tuple[list[Path], list[float]]:
    """The photos in the order of their times (not of their names: frame_9 before frame_10); two photos at one
    time refused."""
    order = np.argsort(np.asarray(ts, float), kind="stable")
    photos, ts = [photos[i] for i in order], [float(ts[i]) for i in order]
    same = np.flatnonzero(np.diff(ts) <= 0)
    if same.size:
        k = int(same[0])
        raise ConfigError(where, f"{photos[k].name}, {photos[k + 1].name}", f"two photos at the same time ({ts[k]} s)")
    return photos, ts


def _photo_times(folder: Path) -> tuple[list[Path], list[float]]:
    photos = sorted(p for p in folder.iterdir() if p.suffix.lower() in PHOTO_SUFFIXES)
    if not photos:
        raise ConfigError(folder.name, str(folder), f"holds no photos ({', '.join(PHOTO_SUFFIXES)})")
    tf = folder / "times.csv"
    if not tf.is_file():
        ts = [_exif_time(p) for p in photos]
        missing = [p.name for p, t in zip(photos, ts) if t is None]
        if missing:
            raise ConfigError(
                folder.name,
                str(folder),
                "a folder of photos needs times.csv (columns: file,t [s]) or EXIF DateTimeOriginal in every photo "
                f"(not in {missing[0]})",
            )
        photos, ts = _by_time(photos, ts, f"{folder.name} EXIF (add SubSecTimeOriginal)")
        return photos, [t - ts[0] for t in ts]
    rows = [r for r in csv.reader(read_text(tf, tf.name).splitlines()) if r and not r[0].startswith("#")]
    if not rows or len(rows[0]) != 2:
        raise ConfigError(tf.name, rows[:1], "must have the header 'file,t [s]'")
    unit = rows[0][1].partition("[")[2].rstrip("]").strip()
    if not unit:
        # a header without a unit left the reader to guess seconds: milliseconds read as seconds made a 2,500 s run
        raise ConfigError(tf.name, ",".join(rows[0]), "the time column must name its unit: 't [s]' or 't [ms]'")
    times = {}
    for r in rows[1:]:
        if len(r) != 2:
            raise ConfigError(tf.name, r, "each row is file,time")
        times[r[0].strip()] = parse_quantity(f"{r[1].strip()} {unit}", "time", f"{tf.name} {r[0]}")
    missing = [p.name for p in photos if p.name not in times]
    if missing:
        raise ConfigError(tf.name, missing[0], "photo without a time")
    return _by_time(photos, [times[p.name] for p in photos], tf.name)


EXIF_IFD, DATETIME_ORIGINAL, SUBSEC_ORIGINAL = 0x8769, 0x9003, 0x9291  # EXIF 2.3 tags (Pillow's ExifTags)


def _exif_time(photo: Path) -> float | None:
    """A photo's EXIF DateTimeOriginal plus SubSecTimeOriginal as seconds since the epoch (the camera's clock, no
    time zone: only differences are used), or None when the photo has none (Pillow reads the tags)."""
    import datetime

    from PIL import Image, UnidentifiedImageError

    try:
        with Image.open(photo) as im:
            ifd = im.getexif().get_ifd(EXIF_IFD)
    except (OSError, UnidentifiedImageError, ValueError):
        return None
    raw, sub = ifd.get(DATETIME_ORIGINAL), ifd.get(SUBSEC_ORIGINAL)
    try:
        t = datetime.datetime.strptime(str(raw).strip("\x00 "), "%Y:%m:%d %H:%M:%S")
    except ValueError:
        return None
    digits = "".join(ch for ch in str(sub or "") if ch.isdigit())
    frac = int(digits) / 10 ** len(digits) if digits else 0.0
    return t.replace(tzinfo=datetime.UTC).timestamp() + frac


def probe(path: str | Path) -> VideoInfo:
    """Size, frame count and rate of a video file or photo folder (raises ConfigError on unreadable input)."""
    path = Path(path)
    if path.is_dir():
        import cv2

        photos, ts = _photo_times(path)
        img = cv2.imread(str(photos[0]), cv2.IMREAD_GRAYSCALE)
        if img is None:
            raise ConfigError(photos[0].name, str(photos[0]), "is not a readable image")
        fps = (len(ts) - 1) / (ts[-1] - ts[0]) if len(ts) > 1 else 1.0
        return VideoInfo(img.shape[1], img.shape[0], len(photos), fps)
    if path.exists() and not path.is_file():
        # a FIFO or a device (/dev/zero) exists but is no file to decode (and would be read forever)
        raise ConfigError(
            path.name, str(path), "is not a regular file (a FIFO or a device): give a video or a photo folder"
        )
    if not path.is_file():
        raise ConfigError(path.name, str(path), "does not exist")
    if path.stat().st_size == 0:
        raise ConfigError(path.name, str(path), "is empty (0 bytes)")
    with _open(path) as c:
        s = c.streams.video[0]
        rate = float(s.average_rate) if s.average_rate else 0.0
        frames = int(s.frames) or int(float(s.duration * s.time_base) * rate if s.duration else 0)
        return VideoInfo(int(s.codec_context.width), int(s.codec_context.height), frames, rate)


def read_frames(path: str | Path, timed: bool = True) -> Iterator[tuple[float, np.ndarray]]:
    """(t [s], grey uint8 (h, w)) per frame: container time stamps (PTS) for a video, ``times.csv`` for a photo
    folder (``timed=False``: a folder's photos by name, t their index -- a calibration, which uses no times).
    Raises ConfigError for an unreadable stream, a codec the decoder lacks, or no frames."""
    import av

    path = Path(path)
    if path.is_dir():
        import cv2

        if timed:
            photos, ts = _photo_times(path)
        else:
            photos = sorted(p for p in path.iterdir() if p.suffix.lower() in PHOTO_SUFFIXES)
            if not photos:
                raise ConfigError(path.name, str(path), f"holds no photos ({', '.join(PHOTO_SUFFIXES)})")
            ts = [float(k) for k in range(len(photos))]
        for p, t in zip(photos, ts):
            img = cv2.imread(str(p), cv2.IMREAD_GRAYSCALE)
            if img is None:
                raise ConfigError(p.name, str(p), "is not a readable image")
            yield t, img
        return
    probe(path)
    n = 0
    with _open(path) as c:
        s = c.streams.video[0]
        s.thread_type = "AUTO"
        try:
            for fr in c.decode(s):
                t = fr.time if fr.time is not None else n / float(s.average_rate or 30)
                n += 1
                if n > MAX_FRAMES:
                    raise ConfigError(path.name, n, f"has more than {MAX_FRAMES} frames")
                yield float(t), fr.to_ndarray(format="gray")
        except av.error.FFmpegError as e:
            raise ConfigError(path.name, s.codec_context.name, f"cannot be decoded here ({type(e).__name__})") from None
    if n == 0:
        raise ConfigError(path.name, str(path), "has no decodable frames (codec missing or empty stream)")


def write_video(path: str | Path, frames, fps: float, crf: int = 18) -> int:
    """Encode RGB uint8 frames (an iterable of (h, w, 3), h and w even) as H.264 (libx264, yuv420p) MP4, atomically
    (a temporary file renamed at the end; marked as pdm-sim's). Returns the number of frames."""
    import fractions

    import av

    path = Path(path)
    tmp = temp_name(path)
    n = 0
    try:
        with av.open(str(tmp), mode="w", format="mp4") as c:
            s = c.add_stream("libx264", rate=fractions.Fraction(fps).limit_denominator(1001))
            s.pix_fmt = "yuv420p"
            s.options = {"crf": str(int(crf)), "preset": "veryfast"}
            for img in frames:
                if n == 0:
                    s.height, s.width = img.shape[:2]
                c.mux(s.encode(av.VideoFrame.from_ndarray(np.ascontiguousarray(img), format="rgb24")))
                n += 1
            c.mux(s.encode())
        tmp.replace(path)
    finally:
        if tmp.exists():
            tmp.unlink()
    mark_own(path)
    return n
