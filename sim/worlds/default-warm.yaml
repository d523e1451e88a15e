# Late afternoon: warm, low sun from the west through the north-west window, warm lamps.
base: default
lights:
  - {kind: ambient, intensity: 0.42, color_bgr: [0.82, 0.95, 1.12]}
  - {kind: directional, intensity: 0.40, color_bgr: [0.7, 0.9, 1.2], direction_deg: 330}
  - {kind: point, intensity: 0.28, color_bgr: [0.8, 0.95, 1.15], position: [1000, 1000], height_mm: 2750}
  - {kind: point, intensity: 0.28, color_bgr: [0.8, 0.95, 1.15], position: [3000, 3000], height_mm: 2750}
  - {kind: point, intensity: 0.18, color_bgr: [0.8, 0.95, 1.15], position: [-1500, 4000], height_mm: 2750}
  - {kind: point, intensity: 0.18, color_bgr: [0.8, 0.95, 1.15], position: [5500, 0], height_mm: 2750}
