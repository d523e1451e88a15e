# "Another day" on the office floor: the hall's doors into R3 and R6 shut (the way
# round is the corridor), chairs, boxes and a sofa moved, people walking, and a warm
# evening light with some lamps off. Every scenario pose stays free.
base: office
surfaces:
  coat_blue:  {texture: fabric, color_bgr: [120, 60, 30], seed: 300, scale_mm: 120}
  coat_red:   {texture: fabric, color_bgr: [40, 40, 170], seed: 301, scale_mm: 120}
  coat_green: {texture: fabric, color_bgr: [60, 130, 60], seed: 302, scale_mm: 120}
move:
  door-hall-r3: {to: [12000, 2500], rotate_deg: 90}     # closed
  door-hall-r6: {to: [12000, 8500], rotate_deg: 90}     # closed
  chair-r1: {to: [1400, 2900], rotate_deg: 40}
  chair-r2: {to: [5300, 1800], rotate_deg: -30}
  chair-r3-1: {by: [-150, -100], rotate_deg: 20}
  chair-r3-4: {by: [300, -150], rotate_deg: -35}
  chair-r4: {to: [3000, 7600], rotate_deg: 15}
  chair-r5: {to: [6600, 9300], rotate_deg: 60}
  bin-r1: {to: [3300, 4600]}
  box-r6-1: {to: [9300, 9800], rotate_deg: 30}
  box-hall: {to: [17300, 3500]}
  sofa-2: {by: [0, -400]}
  plant-hall-1: {to: [12400, 9600]}
people:
  - name: corridor-walker       # up and down the corridor's south lane
    path: [[1000, 5500], [10500, 5500]]
    speed_mm_s: 900
    radius_mm: 230
    height_mm: 1800
    surface: coat_red
  - name: hall-walker
    path: [[13500, 3500], [13500, 8500], [16300, 8500]]
    speed_mm_s: 700
    radius_mm: 220
    height_mm: 1700
    surface: coat_green
  - name: kitchen-guest         # standing at the counter
    path: [[1000, 7500]]
    speed_mm_s: 0
    radius_mm: 220
    height_mm: 1650
    surface: coat_blue
lights:
  - {kind: ambient, intensity: 0.30, color_bgr: [0.82, 0.95, 1.12]}
  - {kind: directional, intensity: 0.15, color_bgr: [0.7, 0.9, 1.2], direction_deg: 200}
  - {kind: point, intensity: 0.30, color_bgr: [0.8, 0.95, 1.15], position: [2000, 2500], height_mm: 2650}
  - {kind: point, intensity: 0.30, color_bgr: [0.8, 0.95, 1.15], position: [10000, 2500], height_mm: 2650}
  - {kind: point, intensity: 0.30, color_bgr: [0.8, 0.95, 1.15], position: [2000, 8750], height_mm: 2650}
  - {kind: point, intensity: 0.20, color_bgr: [0.8, 0.95, 1.15], position: [3000, 5750], height_mm: 2650}
  - {kind: point, intensity: 0.30, color_bgr: [0.8, 0.95, 1.15], position: [15000, 8000], height_mm: 2650}
