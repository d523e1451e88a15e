# People walking inside and outside the arena while the robot works (section 5.1).
base: default
surfaces:
  coat_blue:  {texture: fabric, color_bgr: [120, 60, 30], seed: 100, scale_mm: 120}
  coat_red:   {texture: fabric, color_bgr: [40, 40, 170], seed: 101, scale_mm: 120}
  coat_green: {texture: fabric, color_bgr: [60, 130, 60], seed: 102, scale_mm: 120}
people:
  # a visitor strolling through the arena and back, between the places' rows (clear
  # of every scenario pose and labelled place, and of the boxes on every day)
  - name: inside-walker
    path: [[750, 1250], [2050, 1250]]
    speed_mm_s: 400
    radius_mm: 220
    height_mm: 1750
    surface: coat_blue
  # people crossing the lab around the arena
  - name: lab-walker-south
    path: [[-2200, -1100], [6200, -1100]]
    speed_mm_s: 1100
    radius_mm: 230
    height_mm: 1800
    surface: coat_red
  - name: lab-walker-round
    path: [[-1000, -800], [5000, -800], [5000, 5000], [-1000, 5000]]
    speed_mm_s: 900
    radius_mm: 230
    height_mm: 1700
    surface: coat_green
  - name: door-walker
    path: [[6400, 4650], [4800, 5300], [-1050, 5300], [-1050, -1500], [-1050, 5300], [4800, 5300]]  # and back
    speed_mm_s: 800
    radius_mm: 220
    height_mm: 1850
    surface: coat_blue
