# The office floor on a dark afternoon: overcast outside, half the lamps off.
base: office
lights:
  - {kind: ambient, intensity: 0.26, color_bgr: [1.0, 1.0, 1.0]}
  - {kind: directional, intensity: 0.10, color_bgr: [1.1, 1.0, 0.95], direction_deg: 180}
  - {kind: point, intensity: 0.22, color_bgr: [1.0, 1.0, 1.0], position: [6000, 2500], height_mm: 2650}
  - {kind: point, intensity: 0.22, color_bgr: [1.0, 1.0, 1.0], position: [2000, 8750], height_mm: 2650}
  - {kind: point, intensity: 0.15, color_bgr: [1.0, 1.0, 1.0], position: [9000, 5750], height_mm: 2650}
  - {kind: point, intensity: 0.22, color_bgr: [1.0, 1.0, 1.0], position: [15000, 3000], height_mm: 2650}
