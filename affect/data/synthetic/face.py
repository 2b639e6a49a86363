"""Procedural faces for the synthetic actors, drawn with OpenCV so that dlib's real HOG face
detector finds them and a network trained on real photographs reads their expressions.

A head (:func:`render_head`) is the backdrop, hair, ears, neck and a face shaded for its 3-D
form: a lit forehead, cheekbones, nose bridge and tip, eye sockets in shadow, the sides of
the nose and the space under it darker, the jaw narrowing to the chin. The moving features
(:func:`draw_features`) follow the expression's action units: tapered brows that rise, arch,
tilt and knit (with the furrows each makes on the forehead and between the brows), almond
eyes with iris, pupil, catchlight and lash line whose lids open or narrow, the cheeks' folds
when they rise, and lips that part over the teeth or drop with the jaw. Soft creases are
drawn on a shading map and blurred, so they darken the skin as a fold does instead of being
painted on.

What is drawn (identity, expression, pose) is described in
:mod:`affect.data.synthetic.face_params`, whose names are re-exported here.
"""

from __future__ import annotations

import functools

import cv2
import numpy as np
import numpy.typing as npt

from affect.data.synthetic.face_params import (
    EMOTION_EXPRESSIONS,
    Expression,
    FaceIdentity,
    Pose,
    random_identity,
)

__all__ = [
    "EMOTION_EXPRESSIONS",
    "Expression",
    "FaceIdentity",
    "Pose",
    "draw_features",
    "exposure",
    "finish",
    "random_identity",
    "render_face",
    "render_head",
]

_SHIFT = 4  # OpenCV's fractional coordinates: 4 bits, so features move smoothly
_ONE = 1 << _SHIFT
Colour = tuple[float, float, float]


def _pt(cx: float, cy: float, h: float, x: float, y: float) -> tuple[int, int]:
    return round(cx + x * h), round(cy + y * h)


def render_face(
    ident: FaceIdentity,
    expr: Expression,
    pose: Pose,
    size: tuple[int, int],
    light: float = 0.0,
    background: float = 115.0,
) -> npt.NDArray[np.uint8]:
    """Draw one RGB frame (height x width x 3) of the face.

    Args:
        ident: the face.
        expr: the expression now.
        pose: where the head is.
        size: (width, height) of the frame.
        light: side-lighting strength in [-1, 1] (shading from left or right).
        background: grey level of the backdrop.
    """
    img = render_head(ident, pose, size, light, background)
    draw_features(img, ident, expr, pose)
    return finish(img, pose, 0.0, 0.0, exposure(ident))


class _Canvas:
    """A float RGB region of the frame around the face, drawn in face units.

    Face units: x right and y down from the face centre, in face half-heights.
    """

    def __init__(
        self, img: npt.NDArray[np.uint8] | npt.NDArray[np.float32], pose: Pose, box: tuple
    ) -> None:
        hgt, w = img.shape[:2]
        cx, cy, h = pose.cx, pose.cy, pose.half_height
        left, top, right, bottom = box
        self.x0, self.x1 = max(0, int(cx + left * h) - 1), min(w, int(cx + right * h) + 2)
        self.y0, self.y1 = max(0, int(cy + top * h) - 1), min(hgt, int(cy + bottom * h) + 2)
        self.cx, self.cy, self.h = cx, cy, h
        self.rgb = img[self.y0 : self.y1, self.x0 : self.x1].astype(np.float32)
        self.shape = self.rgb.shape[:2]

    def grid(self) -> tuple[npt.NDArray[np.float32], npt.NDArray[np.float32]]:
        """Face-unit coordinates (x, y) of every pixel of the region."""
        yy, xx = np.mgrid[self.y0 : self.y1, self.x0 : self.x1].astype(np.float32)
        return (xx - self.cx) / self.h, (yy - self.cy) / self.h

    def pts(self, xs: npt.ArrayLike, ys: npt.ArrayLike) -> npt.NDArray[np.int32]:
        """Face-unit points as OpenCV's fixed-point pixel coordinates of the region."""
        px = (self.cx + np.asarray(xs) * self.h - self.x0) * _ONE
        py = (self.cy + np.asarray(ys) * self.h - self.y0) * _ONE
        return np.round(np.stack([px, py], axis=1)).astype(np.int32)

    def px(self, length: float) -> int:
        """A face-unit length as a whole number of pixels (at least 1)."""
        return max(1, round(length * self.h))

    def mask(self) -> npt.NDArray[np.uint8]:
        return np.zeros(self.shape, np.uint8)

    def blob(self, x: float, y: float, sx: float, sy: float) -> npt.NDArray[np.float32]:
        """A Gaussian bump of height 1 at face point (x, y), widths (sx, sy) in face units."""
        gx = (np.arange(self.x0, self.x1, dtype=np.float32) - self.cx) / self.h
        gy = (np.arange(self.y0, self.y1, dtype=np.float32) - self.cy) / self.h
        return np.outer(np.exp(-0.5 * ((gy - y) / sy) ** 2), np.exp(-0.5 * ((gx - x) / sx) ** 2))

    def paint(self, mask: npt.NDArray[np.uint8], colour: Colour, alpha: float = 1.0) -> None:
        """Cover the mask's pixels with ``colour`` (the mask's grey level is the coverage)."""
        x, y, w, h = cv2.boundingRect(mask)  # only where the mask is: features are small
        if w == 0 or h == 0:
            return
        a = mask[y : y + h, x : x + w].astype(np.float32) * (alpha / 255.0)
        region = self.rgb[y : y + h, x : x + w]
        region += (np.asarray(colour, np.float32) - region) * a[..., None]

    def shade(self, darkness: npt.NDArray[np.float32]) -> None:
        """Multiply the skin by ``1 - darkness`` (negative darkness lightens)."""
        self.rgb *= np.clip(1.0 - darkness, 0.2, 1.6)[..., None]

    def write(self, img: npt.NDArray[np.uint8]) -> None:
        img[self.y0 : self.y1, self.x0 : self.x1] = np.clip(self.rgb, 0, 255).astype(np.uint8)


def _fill(c: _Canvas, xs: npt.ArrayLike, ys: npt.ArrayLike) -> npt.NDArray[np.uint8]:
    m = c.mask()
    cv2.fillPoly(m, [c.pts(xs, ys)], 255, cv2.LINE_AA, _SHIFT)
    return m


def _line(
    target: npt.NDArray[np.float32] | npt.NDArray[np.uint8],
    c: _Canvas,
    xs: npt.ArrayLike,
    ys: npt.ArrayLike,
    value: float,
    width: float,
) -> None:
    cv2.polylines(target, [c.pts(xs, ys)], False, value, c.px(width), cv2.LINE_AA, _SHIFT)


def render_head(
    ident: FaceIdentity,
    pose: Pose,
    size: tuple[int, int],
    light: float = 0.0,
    background: float = 115.0,
) -> npt.NDArray[np.uint8]:
    """Backdrop, hair, ears, neck, the shaded face and its nose, without the moving features.

    A clip draws this once and moves it with :func:`finish`: the shading is the costly part.
    """
    w, hgt = size
    cx, cy, h = pose.cx, pose.cy, pose.half_height
    fw = ident.width
    skin = np.array(ident.skin, np.float32)
    hair = tuple(float(v) for v in ident.hair)
    yy, _ = _grid(hgt, w)
    img = np.empty((hgt, w, 3), np.float32)
    img[:] = background * (0.85 + 0.3 * yy[..., None] / hgt)
    c = _Canvas(img, pose, (-1.6, -1.5, 1.6, 2.6))
    if ident.hair_style == 2:  # long hair falls behind the shoulders
        c.paint(_fill(c, *_ellipse(0, 0.05, fw * 1.22, 1.12)), hair)
        c.paint(
            _fill(c, [-fw * 1.22, fw * 1.22, fw * 1.15, -fw * 1.15], [0.05, 0.05, 1.3, 1.3]), hair
        )
    neck = skin * 0.8
    c.paint(_fill(c, [-0.36, 0.36, 0.42, -0.42], [0.4, 0.4, 2.6, 2.6]), tuple(neck.tolist()))
    c.paint(_fill(c, [-1.6, 1.6, 1.6, -1.6], [1.55, 1.55, 2.6, 2.6]), (70.0, 78.0, 96.0))  # shirt
    c.paint(_fill(c, *_ellipse(0, 1.5, 0.42, 0.12)), tuple(neck.tolist()))  # collar opening
    if ident.hair_style != 2:
        c.paint(_fill(c, *_ellipse(0, -0.2, fw * 1.1, 0.98)), hair)
    for s in (-1, 1):  # ears, between brow and nose base
        ex, ey = s * fw * 0.97, ident.eye_y + 0.14
        c.paint(_fill(c, *_ellipse(ex, ey, 0.1, 0.19)), tuple((skin * 0.86).tolist()))
        c.paint(_fill(c, *_ellipse(ex + s * 0.02, ey, 0.045, 0.11)), tuple((skin * 0.66).tolist()))
    gx, gy = c.grid()
    # The face: an egg, narrowing from the cheekbones to the chin.
    taper = 1.0 - ident.jaw * np.clip(gy, 0.0, 1.0) ** 1.5
    u = gx / (fw * taper)
    d = u**2 + gy**2
    inside = d <= 1.0
    nz = np.sqrt(np.clip(1.0 - d, 0.0, 1.0))
    # Skin reflects less than teeth and the whites of the eyes: a lit face stays well below
    # white, so that teeth show against the fairest skin.
    shade = 0.44 + 0.38 * nz**0.55 + 0.2 * light * u
    # Form shading (fractions of the skin's brightness), fixed relative to the face.
    e, b = ident.eye_y, ident.eye_y - ident.brow_gap
    for s in (-1, 1):
        x = s * ident.eye_dx
        shade -= 0.17 * c.blob(x * 0.95, e - 0.01, 0.15, 0.085)  # eye socket
        shade += 0.05 * c.blob(x, b - 0.07, 0.16, 0.05)  # brow ridge
        shade += 0.04 * c.blob(s * 0.36, 0.12, 0.13, 0.08)  # cheekbone
        shade -= 0.07 * c.blob(s * 0.52, 0.5, 0.1, 0.18)  # cheek hollow
        side = 0.11 * (1.0 + 0.6 * s * light)
        shade -= side * c.blob(s * 0.075, (e + ident.nose_y) / 2 + 0.03, 0.03, 0.15)
    shade += 0.08 * c.blob(0.0, (e + ident.nose_y) / 2 - 0.02, 0.03, 0.14)  # bridge
    shade += 0.1 * c.blob(0.0, ident.nose_y - 0.07, 0.045, 0.035)  # tip
    shade -= 0.14 * c.blob(0.0, ident.nose_y + 0.035, 0.09, 0.025)  # under the nose
    shade += 0.05 * c.blob(0.0, 0.86, 0.14, 0.06)  # chin
    shade += 0.04 * c.blob(0.0, -0.5, 0.3, 0.15)  # forehead
    # Skin's sheen: a specular term, the same on every skin tone (so it matters most on dark
    # skin, as in photographs): forehead, nose bridge and tip, cheekbones, chin.
    spec = 0.6 * c.blob(0.0, -0.5, 0.22, 0.1)
    spec += 0.5 * c.blob(0.0, (e + ident.nose_y) / 2, 0.022, 0.12)
    spec += 0.9 * c.blob(0.0, ident.nose_y - 0.07, 0.03, 0.025)
    spec += 0.5 * c.blob(0.0, 0.87, 0.1, 0.045)
    for s in (-1, 1):
        spec += 0.2 * c.blob(s * 0.36 - 0.08 * light, 0.08, 0.1, 0.05)
    sheen = 30.0 * (1.0 + 0.3 * light * np.sign(gx)) * spec
    c.rgb[inside] = skin[None, :] * shade[inside][:, None] + sheen[inside][:, None]
    # The nose's lower edge: wings, creases around them, nostrils.
    dark = np.zeros(c.shape, np.float32)
    ny, nw = ident.nose_y, ident.nose_w
    for s in (-1, 1):
        t = np.linspace(0.0, 1.0, 9)
        _line(
            dark,
            c,
            s * (nw * 0.55 + nw * 0.5 * np.sin(np.pi * (0.15 + 0.8 * t))),
            ny - 0.075 + 0.07 * t,
            0.28,
            0.016,
        )  # wing crease
        c_n = c.mask()
        cv2.ellipse(
            c_n,
            tuple(c.pts([s * 0.045], [ny - 0.008])[0]),
            (c.px(0.03) * _ONE, c.px(0.014) * _ONE),
            s * 15,
            0,
            360,
            255,
            -1,
            cv2.LINE_AA,
            _SHIFT,
        )
        c.paint(c_n, tuple((skin * 0.3).tolist()), 0.85)
    c.shade(cv2.GaussianBlur(dark, (0, 0), max(0.6, 0.012 * h)))
    _draw_fringe(c, ident, hair)
    img[c.y0 : c.y1, c.x0 : c.x1] = c.rgb
    return np.clip(img, 0, 255).astype(np.uint8)


def _ellipse(x: float, y: float, rx: float, ry: float, a0: float = 0.0, a1: float = 360.0):
    t = np.radians(np.linspace(a0, a1, 48))
    return x + rx * np.cos(t), y + ry * np.sin(t)


def _draw_fringe(c: _Canvas, ident: FaceIdentity, hair: Colour) -> None:
    fw = ident.width
    style = ident.hair_style
    if style == 0:  # short, an even fringe
        xs, ys = _ellipse(0, -0.7, fw * 0.97, 0.36, 180, 360)
    elif style == 1:  # side part: low on one side, high on the other
        t = np.linspace(-1, 1, 24)
        cap_x, cap_y = _ellipse(0, -0.2, fw * 1.1, 0.98, 0, -180)
        xs = np.concatenate([fw * 1.02 * t, cap_x])
        ys = np.concatenate([-0.62 - 0.18 * (t + 1) / 2 - 0.05 * (1 - t**2), cap_y])
    elif style == 2:  # long: a fringe and hair down both sides of the face
        xs, ys = _ellipse(0, -0.66, fw * 0.97, 0.36, 180, 360)
        for s in (-1, 1):
            c.paint(
                _fill(
                    c,
                    [s * fw * 0.88, s * fw * 1.22, s * fw * 1.15, s * fw * 0.92],
                    [-0.7, -0.5, 0.6, 0.35],
                ),
                hair,
            )
    else:  # receding: a high hairline
        xs, ys = _ellipse(0, -0.82, fw * 0.9, 0.25, 180, 360)
    c.paint(_fill(c, xs, ys), hair)


def draw_features(
    img: npt.NDArray[np.uint8], ident: FaceIdentity, expr: Expression, pose: Pose
) -> None:
    """Draw brows, eyes and mouth of ``expr`` and the creases they make on ``img`` (in place)."""
    c = _Canvas(img, pose, (-0.8, -0.85, 0.8, 1.0))
    skin = np.array(ident.skin, np.float32)
    fold = np.zeros(c.shape, np.float32)  # creases, blurred before they darken the skin
    soft = np.zeros(c.shape, np.float32)  # broad shading, already smooth
    e = expr
    up = max(0.0, e.brow_raise)
    down = max(0.0, -e.brow_raise)
    knit = max(0.0, e.brow_knit)
    cheek = max(0.0, e.cheek_raise)
    smile = e.smile
    # --- brows (AU1, AU2, AU4) and the furrows they make ---
    brow_colour = tuple(float(v) for v in np.minimum(ident.hair, skin * 0.4) * 0.7)
    ew = ident.eye_size
    t = np.linspace(0.0, 1.0, 11)
    inner_y = 0.0
    for s in (-1, 1):
        x = s * (ident.eye_dx - 1.2 * ew + 2.45 * ew * t - 0.045 * knit * (1 - t) ** 1.5)
        y = ident.eye_y - ident.brow_gap + 0.02 * t**2
        y = y - ident.brow_arch * (1.0 + 0.8 * up) * np.sin(np.pi * (0.15 + 0.7 * t))
        y = y - 0.12 * up + 0.07 * down
        y = y - 0.08 * e.brow_tilt * (1 - t) ** 1.3 + 0.02 * max(0.0, e.brow_tilt) * t
        y = y + 0.01 * knit * (1 - t)
        th = ident.brow_thick * (1.2 - 0.8 * t) * (1.0 + 0.35 * knit * (1 - t)) / 2  # bunched
        c.paint(
            _fill(c, np.concatenate([x, x[::-1]]), np.concatenate([y - th, (y + th)[::-1]])),
            brow_colour,
            0.92,
        )
        inner_y = float(y[0])
        # Under a lowered brow the socket deepens; a raised one lights the upper lid.
        soft += (0.22 * down + 0.1 * knit - 0.05 * up) * c.blob(
            s * ident.eye_dx, ident.eye_y - 0.04, 0.14, 0.06
        )
    if knit > 0:  # vertical furrows between the brows, a fold across the nose's root
        for s in (-1, 1):
            _line(
                fold, c, [s * 0.035, s * 0.028], [inner_y + 0.03, inner_y - 0.1], 0.3 * knit, 0.014
            )
        _line(fold, c, [-0.05, 0.05], [ident.eye_y + 0.02] * 2, 0.1 * knit, 0.02)
    if up > 0:  # horizontal forehead lines
        for i in range(3):
            xs = np.linspace(-0.3, 0.3, 9)
            yb = ident.eye_y - ident.brow_gap - 0.2 - 0.075 * i - 0.12 * up
            _line(fold, c, xs, yb + 0.04 * (xs / 0.3) ** 2, 0.3 * up, 0.014)
    if e.brow_tilt > 0:  # the inner brows' short central lines (the 'grief muscles')
        xs = np.linspace(-0.13, 0.13, 7)
        _line(fold, c, xs, inner_y - 0.08 + 0.03 * (xs / 0.13) ** 2, 0.15 * e.brow_tilt, 0.014)
    # --- eyes (AU5 opens, AU6/AU7 narrow from below) ---
    lid = float(np.clip(e.eye_open, 0.0, 1.7))
    tight = max(0.0, e.lid_tighten)
    up_h = 0.044 * lid * (1.0 - 0.25 * tight - 0.15 * cheek - 0.3 * max(0.0, e.gaze_down))
    lo_h = 0.034 * max(0.1, 1.0 - 0.55 * cheek - 0.6 * tight) * min(1.0, 0.3 + 0.7 * lid)
    tt = np.linspace(-1.0, 1.0, 17)
    # The whites of the eyes and the teeth lie in shadow: a photograph shows them little
    # brighter than the skin around them, darker skin darker whites.
    sclera = tuple(
        np.minimum(0.5 * np.array([218.0, 212.0, 206.0]) + 0.45 * skin, skin * 1.25 + 12).tolist()
    )
    enamel = np.array([232.0, 228.0, 216.0]) * (0.85 + 0.15 * skin / 255.0)
    for s in (-1, 1):
        ex = s * ident.eye_dx
        xs = ex + s * tt * ew
        corner = ident.eye_y + 0.004 - (ident.eye_tilt + 0.008) * (tt + 1) / 2
        yu = corner - up_h * (1 - tt**2) ** 0.8 * (1.0 - 0.15 * tt)
        yl = corner + lo_h * (1 - tt**2) ** 0.9 * (1.0 + 0.1 * tt)
        crease = corner - (up_h + 0.032 - 0.01 * tight) * (1 - tt**2) ** 0.6
        _line(fold, c, xs[1:-1], crease[1:-1], 0.28, 0.014)
        soft += 0.05 * cheek * c.blob(ex, ident.eye_y + 0.06, 0.1, 0.03)  # bulging lid
        _line(
            fold,
            c,
            xs[2:-1],
            (yl + 0.03 + 0.01 * cheek)[2:-1],
            0.05 + 0.25 * cheek + 0.15 * tight,
            0.014,
        )
        if cheek > 0:  # crow's feet
            for k in (-1, 0, 1):
                ox = ex + s * (ew + 0.02)
                _line(
                    fold,
                    c,
                    [ox, ox + s * 0.06],
                    [ident.eye_y, ident.eye_y + 0.035 * k],
                    0.25 * cheek,
                    0.01,
                )
        if up_h + lo_h > 0.008:
            opening = _fill(c, np.concatenate([xs, xs[::-1]]), np.concatenate([yu, yl[::-1]]))
            c.paint(opening, sclera)
            ri = 0.43 * ew
            iris = c.mask()
            iy = ident.eye_y + 0.002 + 0.035 * max(0.0, e.gaze_down)
            ctr = c.pts([ex], [iy])[0]
            cv2.circle(iris, tuple(ctr), c.px(ri) * _ONE, 255, -1, cv2.LINE_AA, _SHIFT)
            c.paint(np.minimum(iris, opening), ident.iris)
            pupil = c.mask()
            cv2.circle(
                pupil, tuple(ctr), round(ri * 0.45 * c.h * _ONE), 255, -1, cv2.LINE_AA, _SHIFT
            )
            c.paint(np.minimum(pupil, opening), (18.0, 14.0, 12.0))
            glint = c.mask()
            gpt = c.pts([ex - 0.3 * ri], [iy - 0.3 * ri])[0]
            cv2.circle(
                glint, tuple(gpt), round(ri * 0.22 * c.h * _ONE), 255, -1, cv2.LINE_AA, _SHIFT
            )
            c.paint(np.minimum(glint, opening), (250.0, 250.0, 250.0), 0.9)
            lower = c.mask()
            _line(lower, c, xs, yl, 255, 0.01)
            c.paint(lower, tuple((skin * 0.55).tolist()), 0.6)
        lash = c.mask()
        _line(lash, c, xs, yu, 255, 0.022)
        c.paint(lash, (34.0, 27.0, 24.0), 0.95)
    # --- mouth (AU12/15 corners, AU17 chin, AU23/24 press, AU25 teeth, AU26 jaw) ---
    my = ident.mouth_y
    press = max(0.0, e.lip_press)
    grin = max(0.0, smile)
    mw = ident.mouth_w * (1.0 + 0.25 * e.mouth_width + 0.25 * grin - 0.12 * press)
    corner_dy = -0.085 * smile
    q = np.linspace(-1.0, 1.0, 25)
    bulge = (1 - q**2) ** 0.6
    line = my + corner_dy * q**2 - 0.025 * max(0.0, e.chin_raise) * (1 - q**2)
    jaw = max(0.0, e.mouth_open)
    teeth = max(0.0, e.teeth)
    mw *= 1.0 - 0.12 * min(jaw, 1.0)  # a dropped jaw pulls the corners in: an oval
    # Dropped alone the jaw opens an oval; over bared teeth the lips pull into a box.
    oval = (1 - np.abs(q) ** (2.0 + 4.0 * min(teeth, 1.0))) ** 0.5
    gap_u = 0.034 * teeth * bulge + 0.05 * jaw * oval
    gap_l = 0.026 * teeth * bulge + 0.24 * jaw * oval
    yui, yli = line - gap_u, line + gap_l
    ul = 0.042 * ident.lip_full * (1 - 0.65 * press) * (1 - 0.35 * grin)
    ll = 0.058 * ident.lip_full * (1 - 0.6 * press) * (1 - 0.3 * grin) * (1 + 0.2 * e.chin_raise)
    bow = 0.25 * np.exp(-(((np.abs(q) - 0.28) / 0.14) ** 2)) - 0.2 * np.exp(-((q / 0.09) ** 2))
    yuo = yui - ul * ((1 - q**2) ** 0.5 + bow)
    ylo = yli + ll * (1 - q**2) ** 0.5
    xs = q * mw
    # Creases around the mouth: nasolabial folds, corners, the lower lip's shadow, the chin.
    for s in (-1, 1):
        k = np.linspace(0.0, 1.0, 9)
        x0, y0 = s * (ident.nose_w + 0.02), ident.nose_y - 0.04
        x2, y2 = s * (mw + 0.06), my + corner_dy + 0.08
        x1, y1 = s * (ident.nose_w + 0.12 + 0.03 * grin), (ident.nose_y + my) / 2 + 0.02
        bx = (1 - k) ** 2 * x0 + 2 * k * (1 - k) * x1 + k**2 * x2
        by = (1 - k) ** 2 * y0 + 2 * k * (1 - k) * y1 + k**2 * y2
        _line(fold, c, bx, by, 0.03 + 0.2 * grin + 0.1 * cheek + 0.2 * teeth, 0.02)
        soft -= 0.14 * cheek * c.blob(s * 0.32, 0.12 - 0.05 * cheek, 0.11, 0.08)
        soft += 0.15 * c.blob(s * mw * 1.02, my + corner_dy, 0.018, 0.014)
    soft += (0.1 + 0.15 * max(0.0, e.chin_raise)) * c.blob(
        0.0, float(ylo[12]) + 0.035 + 0.2 * jaw, 0.13, 0.025
    )
    if e.chin_raise > 0:  # a bunched chin
        for bx_, by_ in ((-0.06, 0.02), (0.05, 0.0), (0.0, 0.06)):
            soft += 0.07 * e.chin_raise * c.blob(bx_, my + 0.26 + by_ + 0.2 * jaw, 0.03, 0.025)
    lip = np.array(ident.lip, np.float32)
    c.paint(
        _fill(c, np.concatenate([xs, xs[::-1]]), np.concatenate([yuo, yui[::-1]])),
        tuple((lip * 0.8).tolist()),
    )
    c.paint(
        _fill(c, np.concatenate([xs, xs[::-1]]), np.concatenate([yli, ylo[::-1]])),
        tuple(lip.tolist()),
    )
    soft -= 0.1 * c.blob(0.0, float(yli[12] + 0.6 * ll), 0.08, 0.015)  # lower lip's sheen
    if float(gap_u.max() + gap_l.max()) > 0.006:
        opening = _fill(c, np.concatenate([xs, xs[::-1]]), np.concatenate([yui, yli[::-1]]))
        c.paint(opening, (42.0, 22.0, 24.0))
        inner = np.abs(q) <= 0.82
        tq = xs[inner]
        top = _fill(
            c,
            np.concatenate([tq, tq[::-1]]),
            np.concatenate(
                [yui[inner] - 0.01, (yui[inner] + 0.012 + 0.045 * min(teeth, 1.0))[::-1]]
            ),
        )
        c.paint(np.minimum(top, opening), tuple(enamel.tolist()), min(1.0, teeth))
        if teeth > 0:
            bottom = _fill(
                c,
                np.concatenate([tq, tq[::-1]]),
                np.concatenate([yli[inner] - 0.045 * min(teeth, 1.0), (yli[inner] + 0.01)[::-1]]),
            )
            c.paint(np.minimum(bottom, opening), tuple((enamel * 0.9).tolist()))
        bite = c.mask()
        _line(bite, c, tq, line[inner] + 0.002 + 0.09 * jaw * bulge[inner], 255, 0.008)
        c.paint(np.minimum(bite, opening), (90.0, 70.0, 65.0), 0.7 * (1.0 - min(1.0, 3 * jaw)))
    else:
        seam = c.mask()
        _line(seam, c, xs, line, 255, 0.012)
        c.paint(seam, tuple((lip * 0.42).tolist()), 0.9)
    c.shade(cv2.GaussianBlur(fold, (0, 0), max(0.6, 0.014 * c.h)) + soft)
    c.write(img)


def exposure(ident: FaceIdentity) -> float:
    """The camera's gain for this face: it meters on the face, so a fair face is exposed a
    little darker and a dark one brighter (skin tones keep their order)."""
    lum = 0.299 * ident.skin[0] + 0.587 * ident.skin[1] + 0.114 * ident.skin[2]
    return float(np.clip(np.sqrt(150.0 / (0.8 * lum)), 0.85, 1.35))


def finish(
    img: npt.NDArray[np.uint8], pose: Pose, dx: float, dy: float, gain: float = 1.0
) -> npt.NDArray[np.uint8]:
    """Roll the head by ``pose.roll_deg`` about its centre, shift it by (dx, dy), blur, and
    scale by the camera's ``gain`` (:func:`exposure`)."""
    h, w = img.shape[:2]
    out = img
    if pose.roll_deg or dx or dy:
        m = np.asarray(cv2.getRotationMatrix2D((pose.cx, pose.cy), pose.roll_deg, 1.0))
        m[:, 2] += np.array([dx, dy])
        # uint8 warps and blurs are several times faster than float ones
        out = np.asarray(
            cv2.warpAffine(img, m, (w, h), flags=cv2.INTER_LINEAR, borderMode=cv2.BORDER_REFLECT),
            np.uint8,
        )
    out = np.asarray(cv2.GaussianBlur(out, (0, 0), max(0.8, pose.half_height / 70.0)), np.uint8)
    return out if gain == 1.0 else np.asarray(cv2.convertScaleAbs(out, alpha=gain), np.uint8)


@functools.lru_cache(maxsize=4)
def _grid(height: int, width: int) -> tuple[npt.NDArray[np.float32], npt.NDArray[np.float32]]:
    yy, xx = np.mgrid[0:height, 0:width].astype(np.float32)
    yy.setflags(write=False)
    xx.setflags(write=False)
    return yy, xx
