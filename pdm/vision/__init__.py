"""Camera geometry and fiducial detection on arrays (numerics: NumPy and OpenCV, never files).

* :mod:`.rig` -- the rig's types (platform markers, object targets, the camera) and where its points are;
* :mod:`.camera` -- the pinhole camera (OpenCV conventions), a look-at pose, projection, viewing rays on a plane;
* :mod:`.detect` -- ArUco detection (contour-refined corners), target centres;
* :mod:`.track` -- a clip's detections -> the camera's pose, wheel centres in the surface frame, sigma, release;
* :mod:`.calibrate` -- intrinsics and distortion from a ChArUco board's views.

Reading the rig file and decoding video are :mod:`pdm.io` (``io/rig.py``, ``io/video.py``); see docs/tracking.md.
"""
