"""The ball in every frame, from its silhouette against the static scene, to sub-pixel precision.

One decoding pass. The camera is fixed, so the first frame is the scene; what differs from it
(after the frame's overall brightness is matched, which removes mains-light flicker) is the
ball. The first frame also holds the ball at rest in the launcher: once the ball has flown, the
place it left differs from the first frame by a ball-sized "ghost" that stays put. The ghost
gives the rest position (the origin) and radius, and the scene behind it comes from a later
frame. Each frame's differing blobs are found on a reduced copy (cheap), and only small
full-resolution crops around them are kept; after the pass every crop is compared with the
clean scene, and the ball's centre is the centroid of its filled silhouette (its outline, not
its brightness: the lit side is not the centre).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from spinrig.host.experiment.video.decode import cv2_module, frames

WORK_HEIGHT = 180  # rows (about) of the reduced copy blobs are found on: every k-th pixel
MAX_BLOBS = 4  # per frame: the ball, the ghost, and a little room for noise
EDGE_NOISE = 0.5  # times the scene's gradient: what compression's shimmer at an edge may add
EDGE_LEVEL = 0.5  # of the ball's contrast with the scene: where its outline is drawn


@dataclass
class Crop:
    frame: int
    box: tuple  # x0, y0, x1, y1 in full-resolution pixels
    pixels: np.ndarray  # BGR uint8
    gain: float


@dataclass
class Track:
    """Per-frame ball centres in pixels (NaN where the ball was not seen whole)."""

    n_frames: int
    width: int
    height: int
    x: np.ndarray
    y: np.ndarray
    area: np.ndarray
    partial: np.ndarray  # the silhouette touched the frame's edge (not a whole ball)
    crops: dict = field(default_factory=dict)  # frame -> (Crop, mask) of the ball
    rest_px: tuple | None = None  # the ball's centre in the launcher (from the ghost)
    rest_radius_px: float | None = None
    launch_frame: int | None = None
    scene: np.ndarray | None = None  # the clean scene (BGR), for pictures
    first_frame: np.ndarray | None = None


def _gain(small, ref_mean):
    return float(sum(cv2_module().mean(small)[:3])) / ref_mean if ref_mean > 0 else 1.0


def _difference(cv2, image, ref, gain):
    """Per-pixel colour distance (sum over channels, saturating at 255) of image from ref * gain."""
    d = cv2.absdiff(image, cv2.convertScaleAbs(ref, alpha=gain))
    return cv2.transform(d, np.ones((1, 3), np.float32))


def edge_allowance(cv2, image):
    """Per-pixel extra threshold: EDGE_NOISE times the scene's colour gradient (float32).

    A compressed video's sharp edges (a ruler, court lines) shimmer from frame to frame by a
    fraction of a pixel; that reads as a difference proportional to the edge's steepness.
    """
    total = cv2.transform(image.astype(np.float32), np.ones((1, 3), np.float32))
    gx = cv2.Sobel(total, cv2.CV_32F, 1, 0, ksize=3)
    gy = cv2.Sobel(total, cv2.CV_32F, 0, 1, ksize=3)
    return EDGE_NOISE * cv2.magnitude(gx, gy) / 8.0


def _blobs(cv2, diff, threshold_map, min_area):
    """The largest regions of diff above threshold_map: [(stats row, centroid)] in diff's pixels."""
    mask = cv2.compare(diff, threshold_map, cv2.CMP_GT)
    if not cv2.countNonZero(mask):
        return []
    bx, by, bw, bh = cv2.boundingRect(mask)  # label only where something differs: most frames hold one ball
    n, _, stats, centroids = cv2.connectedComponentsWithStats(mask[by : by + bh, bx : bx + bw], connectivity=8)
    found = []
    for i in range(1, n):
        if stats[i, cv2.CC_STAT_AREA] >= min_area:
            row = stats[i].copy()
            row[0] += bx
            row[1] += by
            found.append((row, centroids[i] + (bx, by)))
    found.sort(key=lambda s: -s[0][cv2.CC_STAT_AREA])
    return found[:MAX_BLOBS]


def _noise_threshold(diff, allowance):
    """A colour-distance threshold well above the sensor noise and compression of this video."""
    flat = diff[allowance < 4.0]
    return float(max(18.0, 3.0 * np.percentile(flat if flat.size > 100 else diff, 99.5)))


def collect(cap, first):
    """One pass: blobs per frame on a reduced copy, full-resolution crops around them.

    Returns (blob lists per frame, crops per frame, first frame, reduction factor, small threshold).
    """
    cv2 = cv2_module()
    h, w = first.shape[:2]
    k = max(1, round(h / WORK_HEIGHT))
    size = ((w + k - 1) // k, (h + k - 1) // k)
    # every k-th pixel (nearest-neighbour resize picks exactly those, several times faster than slicing)
    ref_small = cv2.resize(first, size, interpolation=cv2.INTER_NEAREST)
    ref_mean = float(sum(cv2.mean(ref_small)[:3]))
    allowance = edge_allowance(cv2, ref_small)
    threshold_map = None
    margin = 2 * k + 3
    threshold = None
    blobs, crops = [], []
    for i, frame in enumerate(frames(cap, first)):
        small = cv2.resize(frame, size, interpolation=cv2.INTER_NEAREST)
        gain = _gain(small, ref_mean)
        diff = _difference(cv2, small, ref_small, gain)
        if threshold is None and i > 0:
            threshold = _noise_threshold(diff, allowance)
            threshold_map = np.clip(threshold + allowance, 0, 255).astype(np.uint8)
        found = _blobs(cv2, diff, threshold_map, 2) if threshold is not None else []
        frame_crops = []
        for stats, centroid in found:
            x0, y0, bw, bh = (int(v) for v in stats[:4])
            box = (
                max(x0 * k - margin, 0),
                max(y0 * k - margin, 0),
                min((x0 + bw) * k + margin, w),
                min((y0 + bh) * k + margin, h),
            )
            frame_crops.append(Crop(i, box, frame[box[1] : box[3], box[0] : box[2]].copy(), gain))
        blobs.append([(np.asarray(c) * k, int(s[4]) * k * k) for s, c in found])
        crops.append(frame_crops)
    return blobs, crops, k, threshold


def _ghost(blobs, k):
    """(centre, frames) of the blob that stays put from some frame to the end: where the ball rested.

    Of the places where blobs recur, those present in most frames from their first appearance
    on (a ghost never goes away, shimmer comes and goes); of those at least half the biggest's
    size, the first to appear.
    """
    points = [(i, c, a) for i, frame_blobs in enumerate(blobs) for c, a in frame_blobs]
    if not points:
        return None, []
    centres = np.array([c for _, c, _ in points])
    places = []
    for c in centres[:: max(1, len(centres) // 300)]:
        near = np.linalg.norm(centres - c, axis=1) < 1.5 * k
        frames_with = sorted({points[j][0] for j in np.flatnonzero(near)})
        span = len(blobs) - frames_with[0]
        if len(frames_with) < max(12, len(blobs) // 4) or len(frames_with) < 0.8 * span:
            continue
        area = np.mean([points[j][2] for j in np.flatnonzero(near)])
        places.append((frames_with[0], -area, centres[near].mean(axis=0), frames_with))
    if not places:
        return None, []
    # ball-sized places (not shimmer); of those the first to appear: a ball that comes to rest in
    # view at the end of the clip is a ghost too, but the launcher's appears as soon as it flies
    biggest = max(-p[1] for p in places)
    first = min((p for p in places if -p[1] >= 0.5 * biggest), key=lambda p: (p[0], p[1]))
    return first[2], first[3]


def _largest_filled(cv2, diff, threshold, close_px):
    mask = (diff > threshold).astype(np.uint8)
    if close_px >= 2:
        kernel = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (close_px | 1, close_px | 1))
        mask = cv2.morphologyEx(mask, cv2.MORPH_CLOSE, kernel)
    contours, _ = cv2.findContours(mask, cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_NONE)
    if not contours:
        return None
    filled = np.zeros_like(mask)
    cv2.drawContours(filled, [max(contours, key=cv2.contourArea)], -1, 1, thickness=-1)
    return filled


def _silhouette(cv2, pixels, ref, gain, threshold, close_px):
    """Filled mask (uint8 0/1) of the largest region differing from the scene, or None.

    Found at the noise threshold first, then cut again at EDGE_LEVEL of the contrast of the
    ball's darkest side: the outline then sits where the ball covers about that fraction of a
    pixel even there, whatever the colours, and compression's ringing around it is left out.
    """
    d = cv2.absdiff(pixels, cv2.convertScaleAbs(ref, alpha=gain)).astype(np.float32)
    diff = cv2.transform(d, np.ones((1, 3), np.float32))
    threshold = threshold + edge_allowance(cv2, ref)
    mask = _largest_filled(cv2, diff, threshold, close_px)
    if mask is None:
        return None
    inner = cv2.erode(mask, cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (close_px | 1, close_px | 1)))
    if inner.any():
        contrast = float(np.percentile(diff[inner > 0], 5))  # the ball's darkest side against the scene
        mask = _largest_filled(cv2, diff, np.maximum(threshold, EDGE_LEVEL * contrast), close_px)
    return mask


def _edge_radius(cv2, pixels, ref, centre, rough):
    """The resting ball's radius: along each ray, where the difference falls to half its value inside.

    Half of the ray's own inner contrast, so the shaded side counts as much as the lit one.
    """
    d = cv2.absdiff(pixels, ref).astype(np.float32)
    diff = cv2.transform(d, np.ones((1, 3), np.float32))
    reach = 1.6 * rough
    rows, cols = 180, max(16, int(reach * 4))
    polar = cv2.warpPolar(diff, (cols, rows), centre, reach, cv2.WARP_POLAR_LINEAR + cv2.INTER_LINEAR)
    r = np.arange(cols) * reach / cols
    inner = polar[:, (r > 0.55 * rough) & (r < 0.8 * rough)]
    edges = []
    for row, level in zip(polar, 0.5 * np.median(inner, axis=1)):
        outside = np.flatnonzero((row < level) & (r > 0.8 * rough))
        if level <= 0 or not len(outside) or outside[0] == 0:
            continue
        k = outside[0]
        a, b = row[k - 1], row[k]
        edges.append(r[k - 1] + (a - level) / (a - b) * (r[k] - r[k - 1]) if a != b else r[k])
    return float(np.median(edges)) if len(edges) > rows // 3 else rough


def _without_threads(cv2, mask, radius_px):
    """The mask with thin threads cut off (kept: its largest part), or None if nothing ball-like is left.

    At the contact the ball sits on the court's edge and on the ruler: compression's shimmer along
    those sharp edges joins the silhouette as a thread a pixel or two thick, which pulls the
    centroid and may reach the crop's edge. An opening by a disc a third of the ball's size cuts
    such threads and leaves a round silhouette as it is.
    """
    size = max(3, int(round(0.6 * radius_px)) | 1) if radius_px else 3
    opened = cv2.morphologyEx(mask, cv2.MORPH_OPEN, cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (size, size)))
    n, labels, stats, _ = cv2.connectedComponentsWithStats(opened, connectivity=8)
    if n < 2:
        return None
    best = 1 + int(np.argmax(stats[1:, cv2.CC_STAT_AREA]))
    return (labels == best).astype(np.uint8)


def _centroid(cv2, mask):
    m = cv2.moments(mask, binaryImage=True)
    if m["m00"] <= 0:
        return None
    return m["m10"] / m["m00"], m["m01"] / m["m00"], m["m00"]


def track(cap, first) -> Track:
    """Decodes the whole clip once and returns the ball's track (see the module's docstring)."""
    cv2 = cv2_module()
    h, w = first.shape[:2]
    ref = first.copy()
    blobs, crops, k, small_threshold = collect(cap, first)
    n = len(blobs)
    result = Track(
        n_frames=n,
        width=w,
        height=h,
        x=np.full(n, np.nan),
        y=np.full(n, np.nan),
        area=np.full(n, np.nan),
        partial=np.zeros(n, bool),
        first_frame=first,
    )
    ghost, ghost_frames = _ghost(blobs, k)
    full_threshold = max(24.0, 0.6 * (small_threshold or 18.0))
    scene = ref.copy()
    if ghost is not None:
        # the scene behind the resting ball: the ghost's crop from late frames where nothing else is near
        late = [i for i in ghost_frames[len(ghost_frames) // 2 :] if len(blobs[i]) >= 1]
        patches = []
        for i in late:
            for crop in crops[i]:
                x0, y0, x1, y1 = crop.box
                if x0 <= ghost[0] <= x1 and y0 <= ghost[1] <= y1:
                    others = [c for c, _ in blobs[i] if np.linalg.norm(c - ghost) > 1.5 * k]
                    far = all(
                        not (x0 - 4 * k <= c[0] <= x1 + 4 * k and y0 - 4 * k <= c[1] <= y1 + 4 * k) for c in others
                    )
                    if far:
                        patches.append(crop)
        if patches:
            box = max((p.box for p in patches), key=lambda b: (b[2] - b[0]) * (b[3] - b[1]))
            same = [p for p in patches if p.box == box][-9:]
            x0, y0, x1, y1 = box
            stack = np.stack([p.pixels.astype(np.float32) / p.gain for p in same])
            scene[y0:y1, x0:x1] = np.clip(np.median(stack, axis=0), 0, 255).astype(np.uint8)
            rest_mask = _silhouette(cv2, ref[y0:y1, x0:x1], scene[y0:y1, x0:x1], 1.0, full_threshold, 3)
            if rest_mask is not None:
                cx, cy, area = _centroid(cv2, rest_mask)
                result.rest_px = (x0 + cx, y0 + cy)
                rough = float(np.sqrt(area / np.pi))
                result.rest_radius_px = _edge_radius(cv2, ref[y0:y1, x0:x1], scene[y0:y1, x0:x1], (cx, cy), rough)
    result.scene = scene
    close_px = 3 if result.rest_radius_px is None else max(3, int(result.rest_radius_px / 3))
    # the moving ball: per frame, the blob that is not the ghost and continues the track
    last = None
    settled = ghost_frames[0] + 3 if ghost_frames else n  # from here on the ghost's crops hold only the scene
    for i in range(n):
        candidates = []
        for crop in crops[i]:
            x0, y0, x1, y1 = crop.box
            if i >= settled and x0 <= ghost[0] <= x1 and y0 <= ghost[1] <= y1 and last is not None:
                if np.hypot(*(last - ghost)) > 4 * (result.rest_radius_px or 4 * k):
                    continue
            mask = _silhouette(cv2, crop.pixels, scene[y0:y1, x0:x1], crop.gain, full_threshold, close_px)
            if mask is None:
                continue
            mask = _without_threads(cv2, mask, result.rest_radius_px)
            c = _centroid(cv2, mask) if mask is not None else None
            if c is None or c[2] < 6:
                continue
            centre = np.array([x0 + c[0], y0 + c[1]])
            if result.rest_px is not None and np.hypot(*(centre - result.rest_px)) < 1.0:
                continue  # the ball still at rest (against the scene behind it), not a moving ball
            edges = (mask[:, 0].any(), mask[0].any(), mask[:, -1].any(), mask[-1].any())
            at_frame = (x0 == 0, y0 == 0, x1 == w, y1 == h)
            if any(e and not f for e, f in zip(edges, at_frame)):
                continue  # cut by its crop: another crop holds this ball whole
            touches = any(e and f for e, f in zip(edges, at_frame))
            candidates.append((centre, c[2], touches, crop, mask))
        if result.rest_radius_px:  # a ball-sized region, not a speck of noise or compression
            ball_area = np.pi * result.rest_radius_px**2
            candidates = [c for c in candidates if 0.3 * ball_area < c[1] < 4.0 * ball_area or c[2]]
        if not candidates:
            continue
        if last is not None:
            candidates.sort(key=lambda c: np.linalg.norm(c[0] - last))
        else:
            candidates.sort(key=lambda c: -c[1])
        centre, area, touches, crop, mask = candidates[0]
        last = centre
        result.x[i], result.y[i], result.area[i] = centre[0], centre[1], area
        result.partial[i] = touches
        result.crops[i] = (crop, mask)
    _keep_continuous(result)
    seen = np.flatnonzero(np.isfinite(result.x))
    if len(seen):
        result.launch_frame = int(seen[0])
    return result


def _keep_continuous(result, least=4):
    """Forgets detections that are not part of a run of `least` frames moving smoothly (noise, flicker)."""
    seen = np.isfinite(result.x)
    if not seen.any():
        return
    step = np.hypot(np.diff(result.x), np.diff(result.y))
    radius = result.rest_radius_px or np.sqrt(np.nanmedian(result.area) / np.pi)
    linked = seen[:-1] & seen[1:] & (step < 4.0 * radius)
    run_id = np.zeros(result.n_frames, int)
    current = 0
    for i in range(result.n_frames):
        if not seen[i]:
            continue
        if i == 0 or not linked[i - 1]:
            current += 1
        run_id[i] = current
    for r in range(1, current + 1):
        members = run_id == r
        if members.sum() < least:
            result.x[members] = result.y[members] = result.area[members] = np.nan
            result.partial[members] = False
            for i in np.flatnonzero(members):
                result.crops.pop(int(i), None)
