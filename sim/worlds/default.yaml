# The thesis arena (section 5.1, figure 13): a 4 x 4 m pen of 500 mm walls inside a
# 10 x 8 m laboratory that the robot's webcam sees over the walls. Lengths in mm,
# angles in degrees counter-clockwise from +x, colours [blue, green, red].
# The arena's corners are (0, 0) and (4000, 4000); the lab runs from (-3000, -2000)
# to (7000, 6000). Robot places sit on the 500 mm grid the 500 mm steps and 90 deg
# turns of the thesis robot can reach exactly.
name: default
seed: 11
arena: [0, 0, 4000, 4000]
ceiling_height_mm: 2800

camera:               # the RGB camera on the mast on top of the thesis robot (its figure 10), high
  height_mm: 950      # enough to see the lab over the 500 mm arena walls (section 5.1)
  tilt_deg: 10        # looking slightly down
  hfov_deg: 60
  width_px: 320
  height_px: 240
  forward_mm: 150

surfaces:
  # arena walls: two brick and two wood finishes; the same surface on two sides
  # makes places that look alike
  brick_red:    {texture: brick, color_bgr: [58, 72, 150], seed: 1, scale_mm: 240}
  brick_grey:   {texture: brick, color_bgr: [120, 124, 130], seed: 2, scale_mm: 240}
  wood_light:   {texture: wood, color_bgr: [96, 160, 205], seed: 3, scale_mm: 600}
  wood_dark:    {texture: wood, color_bgr: [40, 75, 115], seed: 4, scale_mm: 600}
  # the lab
  lab_wall_s:   {texture: plain, color_bgr: [200, 205, 210], seed: 10, scale_mm: 1000}
  lab_wall_n:   {texture: plain, color_bgr: [190, 220, 230], seed: 11, scale_mm: 1000}
  lab_wall_w:   {texture: plain, color_bgr: [215, 200, 180], seed: 12, scale_mm: 1000}
  lab_wall_e:   {texture: brick, color_bgr: [175, 185, 195], seed: 13, scale_mm: 300}
  door:         {texture: door, color_bgr: [60, 90, 130], seed: 20, scale_mm: 900}
  door_frame:   {texture: metal, color_bgr: [70, 70, 75], seed: 21, scale_mm: 200}
  window:       {texture: window, color_bgr: [235, 215, 180], seed: 22, scale_mm: 1500}
  poster_map:   {texture: poster, color_bgr: [160, 120, 60], seed: 30, scale_mm: 800}    # hung twice: look-alikes
  poster_robot: {texture: poster, color_bgr: [50, 140, 200], seed: 31, scale_mm: 700}
  poster_conf:  {texture: poster, color_bgr: [90, 60, 160], seed: 32, scale_mm: 600}
  shelves:      {texture: shelves, color_bgr: [80, 120, 160], seed: 40, scale_mm: 400}
  shelves_grey: {texture: shelves, color_bgr: [150, 150, 150], seed: 41, scale_mm: 400}
  cabinet:      {texture: metal, color_bgr: [160, 165, 170], seed: 42, scale_mm: 300}
  table_top:    {texture: wood, color_bgr: [70, 110, 150], seed: 50, scale_mm: 700}
  chair_blue:   {texture: fabric, color_bgr: [140, 70, 30], seed: 60, scale_mm: 100}
  chair_black:  {texture: fabric, color_bgr: [40, 40, 45], seed: 61, scale_mm: 100}
  charger:      {texture: metal, color_bgr: [40, 60, 60], seed: 70, scale_mm: 150}
  cardboard:    {texture: plain, color_bgr: [90, 150, 190], seed: 80, scale_mm: 400}
  floor_tiles:  {texture: tiles, color_bgr: [150, 155, 160], seed: 90, scale_mm: 300}
  ceiling:      {texture: tiles, color_bgr: [235, 235, 235], seed: 91, scale_mm: 600}

floor: floor_tiles
ceiling: ceiling

walls:
  # the arena: 500 mm fences, two panels per side
  - {name: arena-s-west, start: [0, 0], end: [2000, 0], height_mm: 500, surface: brick_red}
  - {name: arena-s-east, start: [2000, 0], end: [4000, 0], height_mm: 500, surface: brick_red}
  - {name: arena-e-south, start: [4000, 0], end: [4000, 2000], height_mm: 500, surface: wood_light}
  - {name: arena-e-north, start: [4000, 2000], end: [4000, 4000], height_mm: 500, surface: wood_light}
  - {name: arena-n-east, start: [4000, 4000], end: [2000, 4000], height_mm: 500, surface: brick_grey}
  - {name: arena-n-west, start: [2000, 4000], end: [0, 4000], height_mm: 500, surface: wood_light}
  - {name: arena-w-north, start: [0, 4000], end: [0, 2000], height_mm: 500, surface: wood_dark}
  - {name: arena-w-south, start: [0, 2000], end: [0, 0], height_mm: 500, surface: brick_red}
  # the lab's walls, floor to ceiling
  - {name: lab-s, start: [-3000, -2000], end: [7000, -2000], height_mm: 2800, surface: lab_wall_s}
  - {name: lab-e, start: [7000, -2000], end: [7000, 6000], height_mm: 2800, surface: lab_wall_e}
  - {name: lab-n, start: [7000, 6000], end: [-3000, 6000], height_mm: 2800, surface: lab_wall_n}
  - {name: lab-w, start: [-3000, 6000], end: [-3000, -2000], height_mm: 2800, surface: lab_wall_w}
  # doors with their frames (the frame hangs just in front of the wall, the door just in front of the frame)
  - {name: door-s-frame, start: [-1560, -1992], end: [-540, -1992], height_mm: 2160, surface: door_frame}
  - {name: door-s, start: [-1500, -1985], end: [-600, -1985], height_mm: 2100, surface: door}
  - {name: door-e-frame, start: [6992, 4140], end: [6992, 5160], height_mm: 2160, surface: door_frame}
  - {name: door-e, start: [6985, 4200], end: [6985, 5100], height_mm: 2100, surface: door}
  # windows along the north wall, all alike
  - {name: window-n-west, start: [-500, 5990], end: [-2000, 5990], base_mm: 900, height_mm: 1400, surface: window}
  - {name: window-n-mid, start: [4000, 5990], end: [3200, 5990], base_mm: 900, height_mm: 1400, surface: window}
  - {name: window-n-east, start: [6200, 5990], end: [4700, 5990], base_mm: 900, height_mm: 1400, surface: window}
  # posters: the map poster hangs twice (west and east walls) to make look-alike views
  - {name: poster-map-w, start: [-2990, 1400], end: [-2990, 600], base_mm: 1200, height_mm: 1000, surface: poster_map}
  - {name: poster-map-e, start: [6990, 1800], end: [6990, 2600], base_mm: 1200, height_mm: 1000, surface: poster_map}
  - {name: poster-robot, start: [2200, -1990], end: [3000, -1990], base_mm: 1100, height_mm: 1100, surface: poster_robot}
  - {name: poster-conf, start: [-2990, 4700], end: [-2990, 4100], base_mm: 1300, height_mm: 850, surface: poster_conf}

obstacles:
  # furniture of the lab, seen over the arena walls
  - {name: cupboard-w, kind: cupboard, box: {center: [-2760, 2600], size: [460, 1600]}, height_mm: 2000, surface: shelves, movable: false}
  - {name: cupboard-n, kind: cupboard, box: {center: [1500, 5760], size: [1800, 460]}, height_mm: 1900, surface: shelves_grey, movable: false}
  - {name: cabinet-e, kind: cupboard, box: {center: [6770, 600], size: [440, 1200]}, height_mm: 1300, surface: cabinet, movable: false}
  - {name: table-nw, kind: table, box: {center: [-1500, 4300], size: [1400, 800]}, height_mm: 750, surface: table_top}
  - {name: table-se, kind: table, box: {center: [5400, -1200], size: [1400, 800]}, height_mm: 750, surface: table_top}
  - {name: chair-1, kind: chair, box: {center: [-1300, 3500], size: [480, 480], rotation_deg: 10}, height_mm: 900, surface: chair_blue}
  - {name: chair-2, kind: chair, box: {center: [-600, 4500], size: [480, 480], rotation_deg: -20}, height_mm: 900, surface: chair_black}
  - {name: chair-3, kind: chair, box: {center: [5200, -400], size: [480, 480], rotation_deg: 5}, height_mm: 900, surface: chair_blue}
  - {name: chair-4, kind: chair, box: {center: [5100, 4700], size: [480, 480], rotation_deg: 30}, height_mm: 900, surface: chair_black}
  - {name: charger, kind: charger, box: {center: [1000, -1820], size: [400, 260]}, height_mm: 350, surface: charger, movable: false}
  # artificial obstacles inside the arena, each on a grid point the robot then cannot use
  - {name: box-1, kind: box, box: {center: [2000, 2000], size: [300, 300]}, height_mm: 400, surface: cardboard}
  - {name: box-2, kind: box, box: {center: [3000, 1000], size: [300, 300]}, height_mm: 400, surface: cardboard}

people: []

lights:
  - {kind: ambient, intensity: 0.45, color_bgr: [1.0, 1.0, 1.0]}
  - {kind: directional, intensity: 0.30, color_bgr: [1.05, 1.0, 0.95], direction_deg: 260}   # daylight from the north windows
  - {kind: point, intensity: 0.30, color_bgr: [1.0, 1.0, 1.0], position: [1000, 1000], height_mm: 2750}
  - {kind: point, intensity: 0.30, color_bgr: [1.0, 1.0, 1.0], position: [3000, 3000], height_mm: 2750}
  - {kind: point, intensity: 0.20, color_bgr: [1.0, 1.0, 1.0], position: [-1500, 4000], height_mm: 2750}
  - {kind: point, intensity: 0.20, color_bgr: [1.0, 1.0, 1.0], position: [5500, 0], height_mm: 2750}

places:
  # the 14 labelled places of the clustering experiment (section 5.3): [x, y, theta]
  sw-corner-east:   [500, 500, 0]
  sw-corner-north:  [500, 500, 90]
  se-corner-north:  [3500, 500, 90]
  se-corner-west:   [3500, 500, 180]
  ne-corner-west:   [3500, 3500, 180]
  ne-corner-south:  [3500, 3500, 270]
  nw-corner-south:  [500, 3500, 270]
  nw-corner-east:   [500, 3500, 0]
  west-middle-east: [500, 2000, 0]
  east-middle-west: [3500, 2000, 180]
  south-middle-north: [2000, 500, 90]
  north-middle-south: [2000, 3500, 270]
  centre-west-north: [1000, 2000, 90]
  box2-view-south:  [3000, 2000, 270]
  # the navigation scenarios (section 5.4, figure 15): arrows = headings
  scenario1-goal:    [3000, 3000, 90]
  scenario1-start-a: [500, 500, 0]
  scenario1-start-b: [1000, 3500, 270]
  scenario23-start:  [2000, 500, 90]
  scenario2-goal:    [500, 3500, 180]
  scenario3-goal:    [3500, 3000, 0]

scenarios:
  - {name: scenario1, starts: [scenario1-start-a, scenario1-start-b], goal: scenario1-goal}
  - {name: scenario2, starts: [scenario23-start], goal: scenario2-goal}
  - {name: scenario3, starts: [scenario23-start], goal: scenario3-goal}

labelled_places: [sw-corner-east, sw-corner-north, se-corner-north, se-corner-west, ne-corner-west,
                  ne-corner-south, nw-corner-south, nw-corner-east, west-middle-east, east-middle-west,
                  south-middle-north, north-middle-south, centre-west-north, box2-view-south]
