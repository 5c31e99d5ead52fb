"""The rig file (YAML, units as in configs; format in docs/tracking.md) -> :class:`pdm.vision.rig.Rig`, and the
camera calibration file (``camera.yaml``, written by ``pdm-sim track --calibrate``).

Every problem is one :class:`~pdm.ConfigError` line naming the file and field: a missing or unknown key, a size
without a unit, duplicate IDs, overlapping markers, fewer than four platform markers, an unknown dictionary.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..core.errors import ConfigError
from ..core.units import parse_quantity
from ..vision.checks import distortion_problem
from ..vision.detect import aruco_dictionary
from ..vision.rig import CameraModel, CameraPose, Marker, RenderSettings, Rig, Target, intrinsics_from_fov
from .files import read_yaml

__all__ = ["CONFIG_CAMERA_KEYS", "camera_yaml", "config_camera", "load_camera", "load_rig", "rig_yaml"]

MAX_MARKERS = 1000
MAX_PIXELS = 8192  # a side of the camera's image


def _keys(d, allowed, required, where):
    if not isinstance(d, dict):
        raise ConfigError(where, d, "must be a mapping")
    for k in d:
        if k not in allowed:
            raise ConfigError(f"{where}.{k}", d[k], f"unknown key (allowed: {', '.join(allowed)})")
    for k in required:
        if k not in d:
            raise ConfigError(where, "", f"missing key {k!r}")


def _len(v, where):
    return parse_quantity(v, "length", where)


def _int(v, where, lo, hi):
    if isinstance(v, bool) or not isinstance(v, int) or not lo <= v <= hi:
        raise ConfigError(where, v, f"must be a whole number from {lo} to {hi}")
    return int(v)


def _num(v, where, lo, hi):
    if isinstance(v, bool) or not isinstance(v, int | float) or not lo <= float(v) <= hi:
        raise ConfigError(where, v, f"must be a number from {lo} to {hi}")
    return float(v)


def _vec(v, n, where):
    if not isinstance(v, list) or len(v) != n:
        raise ConfigError(where, v, f"must be a list of {n} lengths like ['0.5 m', ...]")
    return tuple(_len(x, f"{where}[{i}]") for i, x in enumerate(v))


def _camera(d, where, base: Path) -> tuple[CameraModel | None, CameraPose | None]:
    allowed = ("width", "height", "fovy", "fx", "fy", "cx", "cy", "distortion", "calibration", "position", "look_at")
    _keys(d, allowed, (), where)
    pose = None
    if ("position" in d) != ("look_at" in d):
        raise ConfigError(where, "", "give both position and look_at, or neither")
    if "position" in d:
        pose = CameraPose(_vec(d["position"], 3, f"{where}.position"), _vec(d["look_at"], 3, f"{where}.look_at"))
    if "calibration" in d:
        if any(k in d for k in ("fovy", "fx", "fy", "cx", "cy", "distortion", "width", "height")):
            raise ConfigError(where, "calibration", "give a calibration file or intrinsics, not both")
        return load_camera(base / str(d["calibration"])), pose
    if "width" not in d and "height" not in d:
        return None, pose
    w = _int(d.get("width"), f"{where}.width", 16, MAX_PIXELS)
    h = _int(d.get("height"), f"{where}.height", 16, MAX_PIXELS)
    if "fovy" in d:
        if any(k in d for k in ("fx", "fy", "cx", "cy")):
            raise ConfigError(where, "fovy", "give fovy or fx/fy/cx/cy, not both")
        fovy = parse_quantity(d["fovy"], "angle", f"{where}.fovy")
        if not 0.01 < fovy < 3.0:
            raise ConfigError(f"{where}.fovy", d["fovy"], "must be between 0.6 and 170 deg")
        cam = intrinsics_from_fov(w, h, fovy)
    else:
        for k in ("fx", "fy", "cx", "cy"):
            if k not in d:
                raise ConfigError(where, "", f"missing key {k!r} (or give fovy)")
        fx, fy = (_num(d[k], f"{where}.{k}", 1.0, 1e6) for k in ("fx", "fy"))
        cx = _num(d["cx"], f"{where}.cx", 0.0, w)
        cy = _num(d["cy"], f"{where}.cy", 0.0, h)
        cam = CameraModel(w, h, np.array([[fx, 0, cx], [0, fy, cy], [0, 0, 1.0]]), np.zeros(5))
    if "distortion" in d:
        dist = d["distortion"]
        if not isinstance(dist, list) or len(dist) not in (4, 5):
            raise ConfigError(f"{where}.distortion", dist, "must be a list [k1, k2, p1, p2] or [k1, k2, p1, p2, k3]")
        coeffs = np.zeros(5)
        coeffs[: len(dist)] = [_num(x, f"{where}.distortion[{i}]", -100, 100) for i, x in enumerate(dist)]
        cam = cam._replace(dist=coeffs)
        why = distortion_problem(cam)
        if why is not None:
            raise ConfigError(f"{where}.distortion", dist, why)
    return cam, pose


def load_camera(path: str | Path) -> CameraModel:
    """A camera calibration file (``width``, ``height``, ``fx``, ``fy``, ``cx``, ``cy``, ``distortion``; optional
    ``rms``) -> CameraModel."""
    path = Path(path)
    doc = read_yaml(path, path.name)
    doc.pop("rms", None)
    cam, _ = _camera(doc, path.name, path.parent)
    if cam is None:
        raise ConfigError(path.name, "", "missing key 'width'")
    return cam


def camera_yaml(cam: CameraModel, rms: float | None = None) -> str:
    """The text of a camera calibration file (the reverse of :func:`load_camera`)."""
    K = cam.K
    lines = [
        "# camera intrinsics (pixels) and OpenCV distortion [k1, k2, p1, p2, k3], written by pdm-sim track --calibrate",
        f"width: {cam.width}",
        f"height: {cam.height}",
        f"fx: {float(K[0, 0])!r}",
        f"fy: {float(K[1, 1])!r}",
        f"cx: {float(K[0, 2])!r}",
        f"cy: {float(K[1, 2])!r}",
        f"distortion: [{', '.join(repr(float(x)) for x in cam.dist)}]",
    ]
    if rms is not None:
        lines.append(f"rms: {float(rms)!r}  # reprojection error of the calibration [px]")
    return "\n".join(lines) + "\n"


MAX_LEAD_IN = 60.0  # s of rest before the release in a rendered clip (1e6 s would be 3e7 frames)


def _lead_in(v, where) -> float:
    t = parse_quantity(v, "time", where)
    if not 0 <= t <= MAX_LEAD_IN:
        raise ConfigError(where, v, f"must be from 0 to {MAX_LEAD_IN:g} s")
    return t


def _render(d, where) -> RenderSettings:
    _keys(d, ("fps", "lead_in", "noise", "blur", "light", "crf"), (), where)
    r = RenderSettings()
    return RenderSettings(
        fps=_num(d.get("fps", r.fps), f"{where}.fps", 1, 240),
        lead_in=_lead_in(d["lead_in"], f"{where}.lead_in") if "lead_in" in d else r.lead_in,
        noise=_num(d.get("noise", r.noise), f"{where}.noise", 0, 50),
        blur=_int(d.get("blur", r.blur), f"{where}.blur", 1, 16),
        light=_num(d.get("light", r.light), f"{where}.light", 0.05, 1.0),
        crf=_int(d.get("crf", r.crf), f"{where}.crf", 0, 51),
    )


def load_rig(path: str | Path) -> Rig:
    """Read and validate a rig file (docs/tracking.md)."""
    path = Path(path)
    f = path.name
    doc = read_yaml(path, f)
    _keys(
        doc,
        ("dictionary", "axle_length", "platform", "targets", "camera", "render"),
        ("dictionary", "platform", "targets", "axle_length"),
        f,
    )
    name = doc["dictionary"]
    try:
        aruco_dictionary(str(name))
    except KeyError:
        raise ConfigError(f"{f} dictionary", name, "is not a cv2.aruco dictionary (e.g. DICT_4X4_50)") from None
    n_ids = int(aruco_dictionary(str(name)).bytesList.shape[0])
    axle = _len(doc["axle_length"], f"{f} axle_length")
    if not 0.001 <= axle <= 10:
        raise ConfigError(f"{f} axle_length", doc["axle_length"], "must be from 1 mm to 10 m")
    plat = doc["platform"]
    if not isinstance(plat, list) or not 4 <= len(plat) <= MAX_MARKERS:
        raise ConfigError(f"{f} platform", plat, f"must be a list of 4 to {MAX_MARKERS} markers")
    seen: dict[int, str] = {}

    def claim(i, where):
        if i in seen:
            raise ConfigError(where, i, f"duplicate ArUco ID (also {seen[i]})")
        seen[i] = where

    markers = []
    for k, m in enumerate(plat):
        w = f"{f} platform[{k}]"
        _keys(m, ("id", "size", "center"), ("id", "size", "center"), w)
        i = _int(m["id"], f"{w}.id", 0, n_ids - 1)
        claim(i, w)
        size = _len(m["size"], f"{w}.size")
        if not 0.002 <= size <= 2:
            raise ConfigError(f"{w}.size", m["size"], "must be from 2 mm to 2 m")
        c = _vec(m["center"], 2, f"{w}.center")
        markers.append(Marker(i, size, c))
    for a in range(len(markers)):
        for b in range(a):
            ma, mb = markers[a], markers[b]
            gap = 0.5 * (ma.size + mb.size)
            if abs(ma.center[0] - mb.center[0]) < gap and abs(ma.center[1] - mb.center[1]) < gap:
                raise ConfigError(f"{f} platform[{a}]", f"id {ma.id}", f"overlaps the marker with id {mb.id}")
    tg = doc["targets"]
    if not isinstance(tg, list) or not 1 <= len(tg) <= 8:
        raise ConfigError(f"{f} targets", tg, "must be a list of one to eight targets (wheel: small, big)")
    targets = []
    for k, tdoc in enumerate(tg):
        w = f"{f} targets[{k}]"
        allowed = ("id", "wheel", "face", "mount", "size", "height", "offset", "lift")
        _keys(tdoc, allowed, ("id", "wheel", "size", "height", "offset"), w)
        i = _int(tdoc["id"], f"{w}.id", 0, n_ids - 1)
        claim(i, w)
        face, mount = tdoc.get("face", "outer"), tdoc.get("mount", "face")
        if face not in ("outer", "inner"):
            raise ConfigError(f"{w}.face", face, "must be outer or inner")
        if mount not in ("face", "rider"):
            raise ConfigError(f"{w}.mount", mount, "must be face or rider")
        if tdoc["wheel"] not in ("small", "big"):
            raise ConfigError(f"{w}.wheel", tdoc["wheel"], "must be small or big")
        if any((t.wheel, t.face, t.mount) == (tdoc["wheel"], face, mount) for t in targets):
            raise ConfigError(
                f"{w}.wheel",
                f"{tdoc['wheel']}, {face}, {mount}",
                "one target per wheel, face and mount (once each per face and mount)",
            )
        size = _len(tdoc["size"], f"{w}.size")
        height = _len(tdoc["height"], f"{w}.height")
        offset = _len(tdoc["offset"], f"{w}.offset")
        lift = _len(tdoc["lift"], f"{w}.lift") if "lift" in tdoc else 0.0
        if not 0.002 <= size <= 1:
            raise ConfigError(f"{w}.size", tdoc["size"], "must be from 2 mm to 1 m")
        if not 0 < height <= 2:
            raise ConfigError(f"{w}.height", tdoc["height"], "must be above the surface, at most 2 m")
        if not 0 <= offset <= 1:
            raise ConfigError(f"{w}.offset", tdoc["offset"], "must be from 0 to 1 m")
        if lift and mount != "rider":
            raise ConfigError(f"{w}.lift", tdoc["lift"], "is for a rider card only (a face target has none)")
        if mount == "rider" and face == "outer" and lift:
            raise ConfigError(f"{w}.lift", tdoc["lift"], "must be 0 for an outer rider (its plane holds the axle line)")
        if mount == "rider" and face == "inner" and not 0 < lift <= 0.1:
            raise ConfigError(
                f"{w}.lift", tdoc.get("lift", "0"), "an inner rider rests on its bearing above the axle: 0 to 100 mm"
            )
        targets.append(Target(i, size, str(tdoc["wheel"]), height, offset, str(face), str(mount), lift))
    for k, t in enumerate(targets):
        if t.face == "inner" and t.offset >= axle:
            raise ConfigError(
                f"{f} targets[{k}].offset",
                f"{t.offset * 1e3:.4g} mm",
                f"an inner target sits between the wheels: less than axle_length ({axle * 1e3:.4g} mm) from its "
                "wheel's centre",
            )
    cam, pose = _camera(doc.get("camera", {}) or {}, f"{f} camera", path.parent)
    render = _render(doc.get("render", {}) or {}, f"{f} render")
    return Rig(str(name), tuple(markers), tuple(targets), axle, cam, pose, render, str(path))


def rig_yaml(rig: Rig) -> str:
    """The text of a rig file that :func:`load_rig` reads back as ``rig`` (lengths in mm, full float precision;
    the camera as fx/fy/cx/cy and distortion, its pose and the render settings when the rig has them): a rig made
    or changed in code -- a benchmark's, with heights set from a simulated object -- written for the tracker."""

    def mm(v) -> str:
        return f"{float(v) * 1e3!r} mm"

    lines = [f"dictionary: {rig.dictionary}", f"axle_length: {mm(rig.axle_length)}", "platform:"]
    for m in rig.markers:
        lines.append(f"  - {{id: {m.id}, size: {mm(m.size)}, center: [{mm(m.center[0])}, {mm(m.center[1])}]}}")
    lines.append("targets:")
    for t in rig.targets:
        lift = f", lift: {mm(t.lift)}" if t.lift else ""
        lines.append(
            f"  - {{id: {t.id}, wheel: {t.wheel}, face: {t.face}, mount: {t.mount}, size: {mm(t.size)}, "
            f"height: {mm(t.height)}, offset: {mm(t.offset)}{lift}}}"
        )
    cam = [] if rig.camera is None else camera_yaml(rig.camera).splitlines()[1:]
    if rig.pose is not None:
        cam += [f"position: [{', '.join(mm(v) for v in rig.pose.position)}]"]
        cam += [f"look_at: [{', '.join(mm(v) for v in rig.pose.look_at)}]"]
    if cam:
        lines += ["camera:", *(f"  {c}" for c in cam)]
    r = rig.render
    lines.append(
        f"render: {{fps: {r.fps!r}, lead_in: {r.lead_in!r} s, noise: {r.noise!r}, blur: {r.blur}, "
        f"light: {r.light!r}, crf: {r.crf}}}"
    )
    return "\n".join(lines) + "\n"


#: What a run config's ``camera:`` section may set (``pdm-sim run CONFIG --video``; docs/tracking.md).
CONFIG_CAMERA_KEYS = ("width", "height", "fovy", "position", "look_at", "fps")


def config_camera(config: str | Path, rig: Rig) -> Rig:
    """``rig`` with the camera of the run config's optional ``camera:`` section (``width``, ``height`` [px],
    ``fovy`` [angle], ``position`` and ``look_at`` [3 lengths, surface frame], ``fps``): what the section gives
    replaces the rig's; what it leaves out stays the rig's (the shipped rig's oblique camera by default). A new
    resolution or field of view makes an ideal camera (no distortion). Bad values: one ConfigError line naming
    the config file and field."""
    path = Path(config)
    doc = read_yaml(path, "config", "a YAML mapping of sections")
    d = doc.get("camera") if isinstance(doc, dict) else None
    if d is None:
        return rig
    where = f"{path.name} camera"
    _keys(d, CONFIG_CAMERA_KEYS, (), where)
    cam, pose, render = rig.camera, rig.pose, rig.render
    if any(k in d for k in ("width", "height", "fovy")):
        w = _int(d["width"], f"{where}.width", 16, MAX_PIXELS) if "width" in d else (cam.width if cam else 1280)
        h = _int(d["height"], f"{where}.height", 16, MAX_PIXELS) if "height" in d else (cam.height if cam else 720)
        for k, v in (("width", w), ("height", h)):
            if v % 2:
                raise ConfigError(f"{where}.{k}", v, "must be even (H.264 video)")
        if "fovy" in d:
            fovy = parse_quantity(d["fovy"], "angle", f"{where}.fovy")
            if not 0.01 < fovy < 3.0:
                raise ConfigError(f"{where}.fovy", d["fovy"], "must be between 0.6 and 170 deg")
        else:
            fovy = cam.fovy if cam is not None else float(np.radians(40.0))
        cam = intrinsics_from_fov(w, h, fovy)
    if "position" in d or "look_at" in d:
        if ("position" in d) != ("look_at" in d):
            raise ConfigError(where, "", "give both position and look_at, or neither")
        pose = CameraPose(_vec(d["position"], 3, f"{where}.position"), _vec(d["look_at"], 3, f"{where}.look_at"))
        if np.allclose(pose.position, pose.look_at):
            raise ConfigError(f"{where}.look_at", d["look_at"], "must differ from the position")
    if "fps" in d:
        render = render._replace(fps=_num(d["fps"], f"{where}.fps", 1, 240))
    return rig._replace(camera=cam, pose=pose, render=render)
