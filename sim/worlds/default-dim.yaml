# A darker day: overcast outside, half the lamps off.
base: default
lights:
  - {kind: ambient, intensity: 0.28, color_bgr: [1.0, 1.0, 1.0]}
  - {kind: directional, intensity: 0.10, color_bgr: [1.1, 1.0, 0.95], direction_deg: 260}
  - {kind: point, intensity: 0.22, color_bgr: [1.0, 1.0, 1.0], position: [1000, 1000], height_mm: 2750}
  - {kind: point, intensity: 0.12, color_bgr: [1.0, 1.0, 1.0], position: [-1500, 4000], height_mm: 2750}
