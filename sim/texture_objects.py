"""The built textures: surfaces drawn as things with edges (brick courses,
planks, book shelves, posters, doors, windows). Each ``draw_*`` takes
``(rng, colour, (width, height))`` and returns a float32 BGR tile; ``textures``
names them and lays them on faces.
"""

from __future__ import annotations

import cv2
import numpy as np

from sim.texture_brushes import fill, modulate, periodic_noise, random_color, text_strokes, tinted, wrap_rect


def draw_brick(rng, color, size):
    """Four bricks per course, 13 courses per tile, half-brick bond; each brick its
    own tint; mortar joints about 10 mm when scale_mm is one brick's length."""
    w, h = size
    mortar = np.array([185, 190, 195], np.float32) * (0.75 + 0.2 * rng.random())
    img = fill(size, mortar)
    courses, per_course = 13, 4
    brick_w = w / per_course
    joint = max(2, int(round(w / 96)))
    for row in range(courses):
        top = int(round(row * h / courses))
        bottom = int(round((row + 1) * h / courses)) - joint
        offset = brick_w / 2 if row % 2 else 0.0
        for col in range(per_course):
            left = int(round(offset + col * brick_w))
            right = int(round(offset + (col + 1) * brick_w)) - joint
            tint = 1.0 + rng.normal(0, 0.09) + rng.normal(0, 0.025, size=3)
            wrap_rect(img, left, top, right, bottom, tinted(color, tint).tolist())
    grit = periodic_noise(rng, (h, w), (1.5, 1.5))
    blotch = periodic_noise(rng, (h, w), (12, 12))
    return modulate(img, 0.05 * grit + 0.06 * blotch, 1.0)


def draw_wood(rng, color, size):
    """Horizontal planks with grain along them, dark joints and a few knots."""
    w, h = size
    planks = 5
    warp = periodic_noise(rng, (h, w), (10, 60))
    grain_noise = periodic_noise(rng, (h, w), (0.8, 25))
    yy = np.arange(h, dtype=np.float32)[:, None]
    img = np.empty((h, w, 3), np.float32)
    plank_h = h / planks
    for p in range(planks):
        y0, y1 = int(round(p * plank_h)), int(round((p + 1) * plank_h))
        freq = 2 * np.pi / rng.uniform(5, 11)
        phase = rng.uniform(0, 2 * np.pi)
        rows = slice(y0, y1)
        rings = np.sin(freq * (yy[rows] + 6 * warp[rows]) + phase)
        shade = 1.0 + rng.normal(0, 0.07) + 0.10 * rings + 0.05 * grain_noise[rows]
        img[rows] = color[None, None, :] * shade[:, :, None]
        joint_w = max(1, h // 110)
        img[y0:y0 + joint_w] *= 0.45
        # one butt joint per plank, at a random place
        x = int(rng.integers(0, w))
        img[y0:y1, x:x + joint_w] *= 0.5
        for _ in range(int(rng.integers(0, 2))):
            cx, cy = int(rng.integers(0, w)), int(rng.integers(y0 + 3, max(y0 + 4, y1 - 3)))
            axes = (int(rng.integers(4, 9)), int(rng.integers(2, 4)))
            knot = img.copy()
            cv2.ellipse(knot, (cx, cy), axes, 0, 0, 360, tinted(color, 0.55).tolist(), -1, cv2.LINE_AA)
            cv2.ellipse(knot, (cx, cy), (axes[0] + 3, axes[1] + 2), 0, 0, 360, tinted(color, 0.75).tolist(), 1, cv2.LINE_AA)
            img[y0:y1] = knot[y0:y1]
    return img


def draw_shelves(rng, color, size):
    """One shelf board per tile carrying a row of books: coloured spines of random
    width and height, a few leaning, title bands across the spines."""
    w, h = size
    back = tinted(color, 0.35)
    img = fill(size, back)
    board_h = max(4, h // 14)
    board = tinted(color, 1.05)
    img[h - board_h:] = board
    img[h - board_h:h - board_h + max(1, board_h // 4)] = tinted(color, 1.35)
    img[h - max(1, board_h // 5):] = tinted(color, 0.3)  # the board's shadowed underside
    x = int(rng.integers(0, 6))
    floor_y = h - board_h
    while x < w - 6:
        book_w = int(rng.integers(w // 28, w // 9))
        if x + book_w > w - 2:
            break
        book_h = int(rng.uniform(0.45, 0.85) * (h - board_h))
        spine = random_color(rng, 25, 220)
        lean = rng.random() < 0.12 and x + book_w + book_h // 3 < w - 2
        if lean:
            angle = np.radians(rng.uniform(8, 22))
            corners = np.array([
                [x, floor_y],
                [x + book_w / np.cos(angle), floor_y],
                [x + book_w / np.cos(angle) + book_h * np.sin(angle), floor_y - book_h * np.cos(angle)],
                [x + book_h * np.sin(angle), floor_y - book_h * np.cos(angle)],
            ], np.int32)
            cv2.fillConvexPoly(img, corners, spine.tolist(), cv2.LINE_AA)
            x = int(corners[:, 0].max()) + int(rng.integers(1, 4))
            continue
        top = floor_y - book_h
        cv2.rectangle(img, (x, top), (x + book_w - 1, floor_y - 1), spine.tolist(), -1)
        for _ in range(int(rng.integers(1, 3))):
            band_y = int(rng.integers(top + 3, max(top + 4, floor_y - 6)))
            band_h = int(rng.integers(2, 6))
            cv2.rectangle(img, (x + 1, band_y), (x + book_w - 2, band_y + band_h), tinted(spine, 1.7).tolist(), -1)
        img[top:floor_y, x:x + 1] *= 0.6
        x += book_w + int(rng.integers(0, 3))
        if rng.random() < 0.05:
            x += int(rng.integers(w // 20, w // 8))
    grit = periodic_noise(rng, (h, w), (1.2, 1.2))
    return modulate(img, grit, 0.04)


def draw_poster(rng, color, size):
    """A printed poster: coloured background, a title, big shapes at many angles,
    paragraphs of text-like strokes, a thin border."""
    w, h = size
    paper = np.clip(color * 0.35 + 165, 0, 255)
    img = fill(size, paper).astype(np.uint8)  # putText draws on 8-bit images only
    ink = tinted(color, 0.35).tolist()
    banner_h = int(h * rng.uniform(0.14, 0.22))
    cv2.rectangle(img, (0, 0), (w, banner_h), color.tolist(), -1)
    letters = "ABCDEFGHIJKLMNOPRSTUVWXYZ"
    title = "".join(rng.choice(list(letters), size=int(rng.integers(4, 8))))
    cv2.putText(img, title, (int(w * 0.07), int(banner_h * 0.75)), cv2.FONT_HERSHEY_DUPLEX,
                banner_h / 40.0, (245, 245, 245), max(1, banner_h // 14), cv2.LINE_AA)
    area_top, area_bottom = banner_h + h // 20, int(h * 0.62)
    for _ in range(int(rng.integers(3, 7))):
        shape_color = random_color(rng).tolist()
        cx = int(rng.integers(w // 8, w - w // 8))
        cy = int(rng.integers(area_top + h // 16, area_bottom - h // 16))
        r = int(rng.integers(w // 14, w // 5))
        kind = int(rng.integers(0, 4))
        if kind == 0:
            cv2.circle(img, (cx, cy), r, shape_color, -1, cv2.LINE_AA)
        elif kind == 1:
            box = cv2.boxPoints(((cx, cy), (2 * r, r * rng.uniform(0.6, 1.6)), float(rng.uniform(0, 180))))
            cv2.fillConvexPoly(img, box.astype(np.int32), shape_color, cv2.LINE_AA)
        elif kind == 2:
            pts = np.array([[cx + r * np.cos(a), cy + r * np.sin(a)]
                            for a in rng.uniform(0, 2 * np.pi) + np.array([0, 2.1, 4.2])], np.int32)
            cv2.fillConvexPoly(img, pts, shape_color, cv2.LINE_AA)
        else:
            pts = np.cumsum(rng.integers(-r, r, size=(5, 2)), axis=0) + [cx, cy]
            cv2.polylines(img, [pts.astype(np.int32)], False, shape_color, max(2, w // 60), cv2.LINE_AA)
    text_strokes(rng, img, w // 12, area_bottom + h // 30, w - w // 12, h - h // 12, max(5, h // 45), ink)
    cv2.rectangle(img, (0, 0), (w - 1, h - 1), tinted(color, 0.5).tolist(), max(2, w // 80))
    return img.astype(np.float32)


def draw_door(rng, color, size):
    """A panelled door: frame, four recessed panels with lit and shaded bevels, a
    lever handle with its rosette at about one metre, a kick plate."""
    w, h = size
    grain = periodic_noise(rng, (h, w), (40, 1.5))
    img = modulate(fill(size, color), grain, 0.05)
    light, dark = tinted(color, 1.35).tolist(), tinted(color, 0.55).tolist()
    margin, gap = w // 7, w // 10
    panel_w = (w - 2 * margin - gap) // 2
    rows = [(int(h * 0.08), int(h * 0.44)), (int(h * 0.58), int(h * 0.84))]
    for (y0, y1) in rows:
        for col in range(2):
            x0 = margin + col * (panel_w + gap)
            x1 = x0 + panel_w
            bevel = max(2, w // 40)
            cv2.rectangle(img, (x0, y0), (x1, y1), dark, bevel)
            cv2.line(img, (x0 + bevel, y1 - bevel), (x1 - bevel, y1 - bevel), light, max(1, bevel // 2))
            cv2.line(img, (x1 - bevel, y0 + bevel), (x1 - bevel, y1 - bevel), light, max(1, bevel // 2))
    handle_y = int(h * (1 - 1000 / 2100))
    handle_x = w - margin // 2 - w // 20
    metal = (190, 190, 195)
    cv2.circle(img, (handle_x, handle_y), max(3, w // 28), metal, -1, cv2.LINE_AA)
    cv2.rectangle(img, (handle_x - w // 6, handle_y - max(2, w // 70)), (handle_x, handle_y + max(2, w // 70)), metal, -1)
    cv2.rectangle(img, (handle_x - w // 6, handle_y + max(2, w // 70)), (handle_x, handle_y + max(3, w // 50)), (90, 90, 95), -1)
    cv2.circle(img, (handle_x, handle_y + w // 9), max(2, w // 60), (60, 60, 60), -1, cv2.LINE_AA)
    plate_top = int(h * 0.92)
    img[plate_top:] = np.array([150, 152, 156], np.float32)
    img[plate_top:plate_top + 2] = 90
    if rng.random() < 0.7:
        sx0, sy0 = int(w * 0.35), int(h * 0.50)
        cv2.rectangle(img, (sx0, sy0), (sx0 + w // 3, sy0 + h // 25), (235, 235, 235), -1)
        text_strokes(rng, img, sx0 + 2, sy0 + 1, sx0 + w // 3 - 2, sy0 + h // 25 - 1, max(4, h // 120), (40, 40, 40))
    cv2.rectangle(img, (0, 0), (w - 1, h - 1), dark, max(2, w // 50))
    return img


def draw_window(rng, color, size):
    """A window: thick frame, mullions, bright sky panes (the surface colour) with
    clouds, the tops of trees and a building across the street."""
    w, h = size
    yy = np.linspace(0, 1, h, dtype=np.float32)[:, None, None]
    sky_top = np.clip(color * 1.05, 0, 255)
    sky_low = np.clip(color * 0.35 + 170, 0, 255)
    img = np.broadcast_to(sky_top * (1 - yy) + sky_low * yy, (h, w, 3)).astype(np.float32).copy()
    clouds = periodic_noise(rng, (h, w), (10, 30))
    img += 30 * np.clip(clouds, 0, None)[:, :, None]
    building = random_color(rng, 90, 170).tolist()
    bx = int(rng.integers(0, w // 2))
    by = int(h * rng.uniform(0.45, 0.6))
    cv2.rectangle(img, (bx, by), (bx + int(w * rng.uniform(0.3, 0.6)), h), building, -1)
    for wy in range(by + 8, h - 6, 18):
        for wx in range(bx + 6, bx + int(w * 0.5), 16):
            cv2.rectangle(img, (wx, wy), (wx + 7, wy + 9), tinted(np.array(building), 0.6).tolist(), -1)
    trees = periodic_noise(rng, (h, w), (6, 6))
    line = h * 0.72 + 14 * periodic_noise(rng, (1, w), (1, 12))[0]
    tree_mask = (np.arange(h)[:, None] > line[None, :] - 8 * trees)
    img[tree_mask] = np.array([40, 90, 55], np.float32) * (1 + 0.25 * trees[tree_mask])[:, None]
    frame = np.array([225, 228, 230], np.float32) * (0.85 + 0.15 * rng.random())
    border = max(4, w // 18)
    cv2.rectangle(img, (0, 0), (w - 1, h - 1), frame.tolist(), border)
    columns = int(rng.integers(2, 4))
    for c in range(1, columns):
        x = int(c * w / columns)
        cv2.line(img, (x, 0), (x, h), frame.tolist(), max(3, border // 2))
    cv2.line(img, (0, int(h * 0.33)), (w, int(h * 0.33)), frame.tolist(), max(3, border // 2))
    img[h - border:] = frame * 0.8
    img[h - border:h - border + 2] = frame * 0.55
    return img
