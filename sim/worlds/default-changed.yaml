# Every change at once, as while testing in the thesis: furniture and boxes moved,
# people walking, and a dim, warm evening light.
base: default
changes_from: [default-day2, default-people]
lights:
  - {kind: ambient, intensity: 0.30, color_bgr: [0.82, 0.95, 1.12]}
  - {kind: directional, intensity: 0.18, color_bgr: [0.7, 0.9, 1.2], direction_deg: 330}
  - {kind: point, intensity: 0.22, color_bgr: [0.8, 0.95, 1.15], position: [1000, 1000], height_mm: 2750}
  - {kind: point, intensity: 0.12, color_bgr: [0.8, 0.95, 1.15], position: [-1500, 4000], height_mm: 2750}
