# An office floor (issue 9): the world navigation is judged on. 18 x 11 m: six rooms
# off one east-west corridor, the corridor opening into a hall at its east end.
#
#   y=11000 +-----------+-----------+-----------+-----------------+
#           |  R4       |  R5       |  R6       |                 |
#           |  kitchen  |  office   |  storage  d     hall        |
#   y=6500  +----d------+----d------+----d------+                 |
#           |   corridor (1.4 m clear, y 5050..6450)              |
#   y=5000  +----d------+----d------+----d------+                 |
#           |  R1       |  R2       |  R3       d                 |
#           |  office   |  office   |  meeting  |                 |
#   y=0     +-----------+-----------+-----------+-----------------+
#          x=0        4000        8000       12000             18000
#
# Walls are 100 mm thick (the outer ones 200), floor to ceiling, with a finish per
# side: ``left`` is seen standing left of the line from start to end. Doorways are
# 1 m gaps centred on grid lines; door leaves are obstacles (open, against the room's
# side of the jamb) that "another day" may close. Look-alikes on purpose: the three
# door pairs face each other across the corridor with identical leaves and frames,
# one poster hangs four times along it, and offices R1 and R2 are furnished alike
# (R2 has a plant, a different poster and a grey chair). Robot places sit on the
# 500 mm grid (multiples of 500) the thesis's 500 mm moves and 90 deg turns reach.
# Lengths in mm, angles in degrees ccw from +x, colours [blue, green, red].
name: office
seed: 23
arena: [0, 0, 18000, 11000]
ceiling_height_mm: 2700
start: hall-entrance-west

camera:               # as in the default world: the mast camera of the thesis robot
  height_mm: 950
  tilt_deg: 10
  hfov_deg: 60
  width_px: 320
  height_px: 240
  forward_mm: 150

surfaces:
  outer:          {texture: plain, color_bgr: [170, 170, 170], seed: 200, scale_mm: 1000}
  corridor_wall:  {texture: plain, color_bgr: [200, 208, 212], seed: 201, scale_mm: 1000}
  office_wall:    {texture: plain, color_bgr: [175, 205, 222], seed: 202, scale_mm: 1000}   # R1, R2, R5 alike
  meeting_wall:   {texture: wood, color_bgr: [70, 115, 160], seed: 203, scale_mm: 600}
  kitchen_wall:   {texture: tiles, color_bgr: [215, 220, 205], seed: 204, scale_mm: 150}
  storage_wall:   {texture: brick, color_bgr: [150, 155, 160], seed: 205, scale_mm: 240}
  hall_wall:      {texture: plain, color_bgr: [210, 215, 225], seed: 206, scale_mm: 1000}
  hall_brick:     {texture: brick, color_bgr: [60, 80, 150], seed: 207, scale_mm: 240}
  door:           {texture: door, color_bgr: [60, 100, 140], seed: 210, scale_mm: 900}     # every door alike
  door_frame:     {texture: metal, color_bgr: [80, 80, 85], seed: 211, scale_mm: 200}
  window:         {texture: window, color_bgr: [235, 215, 180], seed: 212, scale_mm: 1500}
  poster_fire:    {texture: poster, color_bgr: [40, 40, 190], seed: 220, scale_mm: 600}    # four times in the corridor
  poster_map:     {texture: poster, color_bgr: [160, 120, 60], seed: 221, scale_mm: 800}
  poster_team:    {texture: poster, color_bgr: [60, 150, 90], seed: 222, scale_mm: 700}
  poster_sea:     {texture: poster, color_bgr: [170, 120, 40], seed: 223, scale_mm: 700}
  whiteboard:     {texture: plain, color_bgr: [245, 245, 245], seed: 224, scale_mm: 2000}
  desk:           {texture: wood, color_bgr: [80, 130, 170], seed: 230, scale_mm: 700}
  chair_blue:     {texture: fabric, color_bgr: [140, 70, 30], seed: 231, scale_mm: 100}
  chair_grey:     {texture: fabric, color_bgr: [110, 110, 115], seed: 232, scale_mm: 100}
  cupboard:       {texture: shelves, color_bgr: [80, 120, 160], seed: 233, scale_mm: 400}
  shelves_grey:   {texture: shelves, color_bgr: [150, 150, 150], seed: 234, scale_mm: 400}
  cabinet:        {texture: metal, color_bgr: [165, 170, 175], seed: 235, scale_mm: 300}
  fridge:         {texture: metal, color_bgr: [225, 228, 230], seed: 236, scale_mm: 500}
  plant:          {texture: fabric, color_bgr: [40, 120, 40], seed: 237, scale_mm: 80}
  sofa:           {texture: fabric, color_bgr: [50, 50, 150], seed: 238, scale_mm: 120}
  counter:        {texture: wood, color_bgr: [40, 70, 110], seed: 239, scale_mm: 700}
  pillar:         {texture: plain, color_bgr: [190, 190, 195], seed: 240, scale_mm: 800}
  cardboard:      {texture: plain, color_bgr: [90, 150, 190], seed: 241, scale_mm: 400}
  printer:        {texture: metal, color_bgr: [60, 60, 65], seed: 242, scale_mm: 200}
  floor_default:  {texture: tiles, color_bgr: [150, 155, 160], seed: 250, scale_mm: 300}
  carpet_grey:    {texture: carpet, color_bgr: [120, 118, 115], seed: 251, scale_mm: 500}
  carpet_blue:    {texture: carpet, color_bgr: [130, 90, 70], seed: 252, scale_mm: 500}
  floor_wood:     {texture: wood, color_bgr: [60, 110, 160], seed: 253, scale_mm: 900}
  floor_kitchen:  {texture: tiles, color_bgr: [190, 195, 200], seed: 254, scale_mm: 200}
  floor_stone:    {texture: tiles, color_bgr: [140, 150, 165], seed: 255, scale_mm: 600}
  rug_red:        {texture: carpet, color_bgr: [40, 40, 150], seed: 256, scale_mm: 300}
  doormat:        {texture: fabric, color_bgr: [45, 50, 55], seed: 257, scale_mm: 100}
  ceiling:        {texture: tiles, color_bgr: [235, 235, 235], seed: 260, scale_mm: 600}

floor: floor_default
ceiling: ceiling

walls:
  # outer walls, one piece per room so each room's finish goes round it (inside = left)
  - {name: outer-s1, start: [-100, 0], end: [4000, 0], height_mm: 2700, thickness_mm: 200, surface: outer, left: office_wall, right: outer}
  - {name: outer-s2, start: [4000, 0], end: [8000, 0], height_mm: 2700, thickness_mm: 200, surface: outer, left: office_wall, right: outer}
  - {name: outer-s3, start: [8000, 0], end: [12000, 0], height_mm: 2700, thickness_mm: 200, surface: outer, left: meeting_wall, right: outer}
  - {name: outer-s4, start: [12000, 0], end: [18100, 0], height_mm: 2700, thickness_mm: 200, surface: outer, left: hall_brick, right: outer}
  - {name: outer-n1, start: [18100, 11000], end: [12000, 11000], height_mm: 2700, thickness_mm: 200, surface: outer, left: hall_wall, right: outer}
  - {name: outer-n2, start: [12000, 11000], end: [8000, 11000], height_mm: 2700, thickness_mm: 200, surface: outer, left: storage_wall, right: outer}
  - {name: outer-n3, start: [8000, 11000], end: [4000, 11000], height_mm: 2700, thickness_mm: 200, surface: outer, left: office_wall, right: outer}
  - {name: outer-n4, start: [4000, 11000], end: [-100, 11000], height_mm: 2700, thickness_mm: 200, surface: outer, left: kitchen_wall, right: outer}
  - {name: outer-w-north, start: [0, 11000], end: [0, 6500], height_mm: 2700, thickness_mm: 200, surface: outer, left: kitchen_wall, right: outer}
  - {name: outer-w-corridor, start: [0, 6500], end: [0, 5000], height_mm: 2700, thickness_mm: 200, surface: outer, left: corridor_wall, right: outer}
  - {name: outer-w-south, start: [0, 5000], end: [0, 0], height_mm: 2700, thickness_mm: 200, surface: outer, left: office_wall, right: outer}
  - {name: outer-e, start: [18000, 0], end: [18000, 11000], height_mm: 2700, thickness_mm: 200, surface: outer, left: hall_wall, right: outer}
  # the corridor: south side (left = the corridor), north side (right = the corridor)
  - {name: corridor-s1, start: [0, 5000], end: [1500, 5000], height_mm: 2700, thickness_mm: 100, surface: office_wall, left: corridor_wall, right: office_wall}
  - {name: corridor-s2, start: [2500, 5000], end: [4000, 5000], height_mm: 2700, thickness_mm: 100, surface: office_wall, left: corridor_wall, right: office_wall}
  - {name: corridor-s3, start: [4000, 5000], end: [5500, 5000], height_mm: 2700, thickness_mm: 100, surface: office_wall, left: corridor_wall, right: office_wall}
  - {name: corridor-s4, start: [6500, 5000], end: [8000, 5000], height_mm: 2700, thickness_mm: 100, surface: office_wall, left: corridor_wall, right: office_wall}
  - {name: corridor-s5, start: [8000, 5000], end: [9500, 5000], height_mm: 2700, thickness_mm: 100, surface: meeting_wall, left: corridor_wall, right: meeting_wall}
  - {name: corridor-s6, start: [10500, 5000], end: [12050, 5000], height_mm: 2700, thickness_mm: 100, surface: meeting_wall, left: corridor_wall, right: meeting_wall}
  - {name: corridor-n1, start: [0, 6500], end: [1500, 6500], height_mm: 2700, thickness_mm: 100, surface: corridor_wall, left: kitchen_wall, right: corridor_wall}
  - {name: corridor-n2, start: [2500, 6500], end: [4000, 6500], height_mm: 2700, thickness_mm: 100, surface: corridor_wall, left: kitchen_wall, right: corridor_wall}
  - {name: corridor-n3, start: [4000, 6500], end: [5500, 6500], height_mm: 2700, thickness_mm: 100, surface: corridor_wall, left: office_wall, right: corridor_wall}
  - {name: corridor-n4, start: [6500, 6500], end: [8000, 6500], height_mm: 2700, thickness_mm: 100, surface: corridor_wall, left: office_wall, right: corridor_wall}
  - {name: corridor-n5, start: [8000, 6500], end: [9500, 6500], height_mm: 2700, thickness_mm: 100, surface: corridor_wall, left: storage_wall, right: corridor_wall}
  - {name: corridor-n6, start: [10500, 6500], end: [12050, 6500], height_mm: 2700, thickness_mm: 100, surface: corridor_wall, left: storage_wall, right: corridor_wall}
  # walls between the rooms (south -> north: left = the west room)
  - {name: divider-r1-r2, start: [4000, 0], end: [4000, 5000], height_mm: 2700, thickness_mm: 100, surface: office_wall, left: office_wall, right: office_wall}
  - {name: divider-r2-r3, start: [8000, 0], end: [8000, 5000], height_mm: 2700, thickness_mm: 100, surface: meeting_wall, left: office_wall, right: meeting_wall}
  - {name: divider-r4-r5, start: [4000, 6500], end: [4000, 11000], height_mm: 2700, thickness_mm: 100, surface: office_wall, left: kitchen_wall, right: office_wall}
  - {name: divider-r5-r6, start: [8000, 6500], end: [8000, 11000], height_mm: 2700, thickness_mm: 100, surface: storage_wall, left: office_wall, right: storage_wall}
  # the hall's west wall, with doors into R3 (y 2000..3000) and R6 (y 8000..9000)
  - {name: hall-w-r3-south, start: [12000, 0], end: [12000, 2000], height_mm: 2700, thickness_mm: 100, surface: hall_wall, left: meeting_wall, right: hall_wall}
  - {name: hall-w-r3-north, start: [12000, 3000], end: [12000, 5050], height_mm: 2700, thickness_mm: 100, surface: hall_wall, left: meeting_wall, right: hall_wall}
  - {name: hall-w-r6-south, start: [12000, 6450], end: [12000, 8000], height_mm: 2700, thickness_mm: 100, surface: hall_wall, left: storage_wall, right: hall_wall}
  - {name: hall-w-r6-north, start: [12000, 9000], end: [12000, 11000], height_mm: 2700, thickness_mm: 100, surface: hall_wall, left: storage_wall, right: hall_wall}
  # over every doorway a lintel from 2100 mm to the ceiling; a frame round it on the corridor's and the hall's side (alike)
  - {name: lintel-s2, start: [1500, 5000], end: [2500, 5000], base_mm: 2100, height_mm: 600, thickness_mm: 100, surface: corridor_wall, left: corridor_wall, right: office_wall}
  - {name: lintel-n2, start: [1500, 6500], end: [2500, 6500], base_mm: 2100, height_mm: 600, thickness_mm: 100, surface: corridor_wall, left: kitchen_wall, right: corridor_wall}
  - {name: frame-s2-a, start: [1440, 5058], end: [1500, 5058], height_mm: 2160, surface: door_frame}
  - {name: frame-s2-b, start: [2500, 5058], end: [2560, 5058], height_mm: 2160, surface: door_frame}
  - {name: frame-s2-top, start: [1440, 5058], end: [2560, 5058], base_mm: 2100, height_mm: 60, surface: door_frame}
  - {name: frame-n2-a, start: [2560, 6442], end: [2500, 6442], height_mm: 2160, surface: door_frame}
  - {name: frame-n2-b, start: [1500, 6442], end: [1440, 6442], height_mm: 2160, surface: door_frame}
  - {name: frame-n2-top, start: [2560, 6442], end: [1440, 6442], base_mm: 2100, height_mm: 60, surface: door_frame}
  - {name: lintel-s6, start: [5500, 5000], end: [6500, 5000], base_mm: 2100, height_mm: 600, thickness_mm: 100, surface: corridor_wall, left: corridor_wall, right: office_wall}
  - {name: lintel-n6, start: [5500, 6500], end: [6500, 6500], base_mm: 2100, height_mm: 600, thickness_mm: 100, surface: corridor_wall, left: office_wall, right: corridor_wall}
  - {name: frame-s6-a, start: [5440, 5058], end: [5500, 5058], height_mm: 2160, surface: door_frame}
  - {name: frame-s6-b, start: [6500, 5058], end: [6560, 5058], height_mm: 2160, surface: door_frame}
  - {name: frame-s6-top, start: [5440, 5058], end: [6560, 5058], base_mm: 2100, height_mm: 60, surface: door_frame}
  - {name: frame-n6-a, start: [6560, 6442], end: [6500, 6442], height_mm: 2160, surface: door_frame}
  - {name: frame-n6-b, start: [5500, 6442], end: [5440, 6442], height_mm: 2160, surface: door_frame}
  - {name: frame-n6-top, start: [6560, 6442], end: [5440, 6442], base_mm: 2100, height_mm: 60, surface: door_frame}
  - {name: lintel-s10, start: [9500, 5000], end: [10500, 5000], base_mm: 2100, height_mm: 600, thickness_mm: 100, surface: corridor_wall, left: corridor_wall, right: meeting_wall}
  - {name: lintel-n10, start: [9500, 6500], end: [10500, 6500], base_mm: 2100, height_mm: 600, thickness_mm: 100, surface: corridor_wall, left: storage_wall, right: corridor_wall}
  - {name: frame-s10-a, start: [9440, 5058], end: [9500, 5058], height_mm: 2160, surface: door_frame}
  - {name: frame-s10-b, start: [10500, 5058], end: [10560, 5058], height_mm: 2160, surface: door_frame}
  - {name: frame-s10-top, start: [9440, 5058], end: [10560, 5058], base_mm: 2100, height_mm: 60, surface: door_frame}
  - {name: frame-n10-a, start: [10560, 6442], end: [10500, 6442], height_mm: 2160, surface: door_frame}
  - {name: frame-n10-b, start: [9500, 6442], end: [9440, 6442], height_mm: 2160, surface: door_frame}
  - {name: frame-n10-top, start: [10560, 6442], end: [9440, 6442], base_mm: 2100, height_mm: 60, surface: door_frame}
  - {name: lintel-hall-r3, start: [12000, 2000], end: [12000, 3000], base_mm: 2100, height_mm: 600, thickness_mm: 100, surface: hall_wall, left: meeting_wall, right: hall_wall}
  - {name: frame-hall-r3-a, start: [12058, 1940], end: [12058, 2000], height_mm: 2160, surface: door_frame}
  - {name: frame-hall-r3-b, start: [12058, 3000], end: [12058, 3060], height_mm: 2160, surface: door_frame}
  - {name: frame-hall-r3-top, start: [12058, 1940], end: [12058, 3060], base_mm: 2100, height_mm: 60, surface: door_frame}
  - {name: lintel-hall-r6, start: [12000, 8000], end: [12000, 9000], base_mm: 2100, height_mm: 600, thickness_mm: 100, surface: hall_wall, left: storage_wall, right: hall_wall}
  - {name: frame-hall-r6-a, start: [12058, 7940], end: [12058, 8000], height_mm: 2160, surface: door_frame}
  - {name: frame-hall-r6-b, start: [12058, 9000], end: [12058, 9060], height_mm: 2160, surface: door_frame}
  - {name: frame-hall-r6-top, start: [12058, 7940], end: [12058, 9060], base_mm: 2100, height_mm: 60, surface: door_frame}
  # posters: the fire poster four times along the corridor (look-alikes), a map by the hall
  - {name: poster-fire-s1, start: [3700, 5060], end: [4300, 5060], base_mm: 1200, height_mm: 800, surface: poster_fire}
  - {name: poster-fire-n1, start: [4300, 6440], end: [3700, 6440], base_mm: 1200, height_mm: 800, surface: poster_fire}
  - {name: poster-fire-s2, start: [7700, 5060], end: [8300, 5060], base_mm: 1200, height_mm: 800, surface: poster_fire}
  - {name: poster-fire-n2, start: [8300, 6440], end: [7700, 6440], base_mm: 1200, height_mm: 800, surface: poster_fire}
  - {name: poster-map, start: [250, 6200], end: [250, 5300], base_mm: 1100, height_mm: 1000, surface: poster_map}  # hung on the corridor's west end
  - {name: poster-team-r1, start: [110, 4200], end: [110, 3400], base_mm: 1200, height_mm: 900, surface: poster_team}
  - {name: poster-sea-r2, start: [4060, 4200], end: [4060, 3400], base_mm: 1200, height_mm: 900, surface: poster_sea}
  - {name: poster-team-r5, start: [4060, 10200], end: [4060, 9400], base_mm: 1200, height_mm: 900, surface: poster_team}
  - {name: whiteboard-r3, start: [11000, 110], end: [9000, 110], base_mm: 900, height_mm: 1200, surface: whiteboard}
  - {name: poster-hall, start: [17890, 8000], end: [17890, 9000], base_mm: 1200, height_mm: 1100, surface: poster_map}
  # windows: the hall's east wall and the north offices
  - {name: window-hall-e1, start: [17890, 1500], end: [17890, 3500], base_mm: 900, height_mm: 1500, surface: window}
  - {name: window-hall-e2, start: [17890, 4500], end: [17890, 6500], base_mm: 900, height_mm: 1500, surface: window}
  - {name: window-r5, start: [7000, 10890], end: [5000, 10890], base_mm: 900, height_mm: 1400, surface: window}
  - {name: window-r4, start: [3000, 10890], end: [1000, 10890], base_mm: 900, height_mm: 1400, surface: window}

obstacles:
  # door leaves, open: hinged at the west (or south) jamb, swung into the room
  - {name: door-s2, kind: door, box: {center: [1525, 4500], size: [40, 900]}, height_mm: 2050, surface: door}
  - {name: door-n2, kind: door, box: {center: [1525, 7000], size: [40, 900]}, height_mm: 2050, surface: door}
  - {name: door-s6, kind: door, box: {center: [5525, 4500], size: [40, 900]}, height_mm: 2050, surface: door}
  - {name: door-n6, kind: door, box: {center: [5525, 7000], size: [40, 900]}, height_mm: 2050, surface: door}
  - {name: door-s10, kind: door, box: {center: [10475, 4500], size: [40, 900]}, height_mm: 2050, surface: door}
  - {name: door-n10, kind: door, box: {center: [9525, 7000], size: [40, 900]}, height_mm: 2050, surface: door}
  - {name: door-hall-r3, kind: door, box: {center: [11500, 2025], size: [900, 40]}, height_mm: 2050, surface: door}
  - {name: door-hall-r6, kind: door, box: {center: [11500, 8025], size: [900, 40]}, height_mm: 2050, surface: door}
  # R1 and R2: the same office (R2: a grey chair and a plant)
  - {name: desk-r1, kind: table, box: {center: [450, 2250], size: [700, 1500]}, height_mm: 750, surface: desk}
  - {name: chair-r1, kind: chair, box: {center: [1100, 2400], size: [480, 480], rotation_deg: 10}, height_mm: 900, surface: chair_blue}
  - {name: cupboard-r1, kind: cupboard, box: {center: [2900, 330], size: [1600, 460]}, height_mm: 1900, surface: cupboard, movable: false}
  - {name: bin-r1, kind: box, box: {center: [3700, 4600], size: [300, 300]}, height_mm: 450, surface: cardboard}
  - {name: desk-r2, kind: table, box: {center: [4450, 2250], size: [700, 1500]}, height_mm: 750, surface: desk}
  - {name: chair-r2, kind: chair, box: {center: [5100, 2400], size: [480, 480], rotation_deg: 10}, height_mm: 900, surface: chair_grey}
  - {name: cupboard-r2, kind: cupboard, box: {center: [6900, 330], size: [1600, 460]}, height_mm: 1900, surface: cupboard, movable: false}
  - {name: bin-r2, kind: box, box: {center: [7700, 4600], size: [300, 300]}, height_mm: 450, surface: cardboard}
  - {name: plant-r2, kind: plant, box: {center: [7650, 2500], size: [400, 400]}, height_mm: 1300, surface: plant}
  # R3: the meeting room
  - {name: table-r3, kind: table, box: {center: [9750, 2250], size: [1600, 900]}, height_mm: 750, surface: desk}
  - {name: chair-r3-1, kind: chair, box: {center: [9350, 1500], size: [460, 460]}, height_mm: 900, surface: chair_blue}
  - {name: chair-r3-2, kind: chair, box: {center: [10150, 1500], size: [460, 460], rotation_deg: 5}, height_mm: 900, surface: chair_blue}
  - {name: chair-r3-3, kind: chair, box: {center: [9350, 3000], size: [460, 460], rotation_deg: -5}, height_mm: 900, surface: chair_blue}
  - {name: chair-r3-4, kind: chair, box: {center: [10150, 3000], size: [460, 460]}, height_mm: 900, surface: chair_blue}
  # R4: the kitchen
  - {name: counter-r4, kind: cupboard, box: {center: [350, 8750], size: [500, 3000]}, height_mm: 900, surface: counter, movable: false}
  - {name: fridge-r4, kind: cupboard, box: {center: [350, 10500], size: [600, 700]}, height_mm: 1800, surface: fridge, movable: false}
  - {name: table-r4, kind: table, box: {center: [2500, 9000], size: [1000, 1000]}, height_mm: 750, surface: desk}
  - {name: chair-r4, kind: chair, box: {center: [2500, 8150], size: [460, 460]}, height_mm: 900, surface: chair_grey}
  # R5: the third office (R1's furniture, mirrored)
  - {name: desk-r5, kind: table, box: {center: [7550, 8750], size: [700, 1500]}, height_mm: 750, surface: desk}
  - {name: chair-r5, kind: chair, box: {center: [6900, 8600], size: [480, 480], rotation_deg: -10}, height_mm: 900, surface: chair_blue}
  - {name: cupboard-r5, kind: cupboard, box: {center: [5100, 10670], size: [1600, 460]}, height_mm: 1900, surface: cupboard, movable: false}
  # R6: storage and the printer
  - {name: shelves-r6-1, kind: cupboard, box: {center: [9000, 10670], size: [1800, 460]}, height_mm: 2000, surface: shelves_grey, movable: false}
  - {name: shelves-r6-2, kind: cupboard, box: {center: [8330, 8750], size: [460, 1800]}, height_mm: 2000, surface: shelves_grey, movable: false}
  - {name: printer-r6, kind: cupboard, box: {center: [11000, 7100], size: [800, 600]}, height_mm: 1100, surface: printer}
  - {name: box-r6-1, kind: box, box: {center: [10000, 10000], size: [400, 400]}, height_mm: 500, surface: cardboard}
  - {name: box-r6-2, kind: box, box: {center: [10500, 9250], size: [300, 300], rotation_deg: 15}, height_mm: 400, surface: cardboard}
  # the hall: reception desk, sofas, plants and two pillars
  - {name: reception, kind: table, box: {center: [16000, 2750], size: [800, 2500]}, height_mm: 1100, surface: counter, movable: false}
  - {name: sofa-1, kind: sofa, box: {center: [14750, 9300], size: [2000, 800]}, height_mm: 800, surface: sofa}
  - {name: sofa-2, kind: sofa, box: {center: [17100, 8250], size: [800, 1600]}, height_mm: 800, surface: sofa}
  - {name: pillar-1, kind: pillar, box: {center: [14750, 4000], size: [400, 400]}, height_mm: 2700, surface: pillar, movable: false}
  - {name: pillar-2, kind: pillar, box: {center: [14750, 7500], size: [400, 400]}, height_mm: 2700, surface: pillar, movable: false}
  - {name: plant-hall-1, kind: plant, box: {center: [12500, 10500], size: [400, 400]}, height_mm: 1400, surface: plant}
  - {name: plant-hall-2, kind: plant, box: {center: [17500, 500], size: [400, 400]}, height_mm: 1400, surface: plant}
  - {name: box-hall, kind: box, box: {center: [13500, 1000], size: [400, 400]}, height_mm: 500, surface: cardboard}

floors:
  # rooms' floors over the default tiles (the hall keeps them)
  - {name: corridor, box: {center: [6000, 5750], size: [12000, 1500]}, surface: carpet_grey}
  - {name: r1, box: {center: [2000, 2500], size: [4000, 5000]}, surface: carpet_blue}
  - {name: r2, box: {center: [6000, 2500], size: [4000, 5000]}, surface: carpet_blue}
  - {name: r3, box: {center: [10000, 2500], size: [4000, 5000]}, surface: floor_wood}
  - {name: r4, box: {center: [2000, 8750], size: [4000, 4500]}, surface: floor_kitchen}
  - {name: r5, box: {center: [6000, 8750], size: [4000, 4500]}, surface: carpet_blue}
  - {name: r6, box: {center: [10000, 8750], size: [4000, 4500]}, surface: carpet_grey}
  - {name: hall, box: {center: [15000, 5500], size: [6000, 11000]}, surface: floor_stone}

rugs:
  - {name: rug-hall, box: {center: [15000, 8000], size: [2400, 1600]}, surface: rug_red}
  - {name: doormat-hall, box: {center: [12500, 5750], size: [800, 1200]}, surface: doormat}

people: []

lights:
  - {kind: ambient, intensity: 0.42, color_bgr: [1.0, 1.0, 1.0]}
  - {kind: directional, intensity: 0.28, color_bgr: [1.05, 1.0, 0.95], direction_deg: 180}   # daylight from the hall's east windows
  - {kind: point, intensity: 0.3, color_bgr: [1.0, 1.0, 1.0], position: [2000, 2500], height_mm: 2650}
  - {kind: point, intensity: 0.3, color_bgr: [1.0, 1.0, 1.0], position: [6000, 2500], height_mm: 2650}
  - {kind: point, intensity: 0.3, color_bgr: [1.0, 1.0, 1.0], position: [10000, 2500], height_mm: 2650}
  - {kind: point, intensity: 0.3, color_bgr: [1.0, 1.0, 1.0], position: [2000, 8750], height_mm: 2650}
  - {kind: point, intensity: 0.3, color_bgr: [1.0, 1.0, 1.0], position: [6000, 8750], height_mm: 2650}
  - {kind: point, intensity: 0.25, color_bgr: [1.0, 1.0, 1.0], position: [10000, 8750], height_mm: 2650}
  - {kind: point, intensity: 0.2, color_bgr: [1.0, 1.0, 1.0], position: [3000, 5750], height_mm: 2650}
  - {kind: point, intensity: 0.2, color_bgr: [1.0, 1.0, 1.0], position: [9000, 5750], height_mm: 2650}
  - {kind: point, intensity: 0.3, color_bgr: [1.0, 1.0, 1.0], position: [15000, 3000], height_mm: 2650}
  - {kind: point, intensity: 0.3, color_bgr: [1.0, 1.0, 1.0], position: [15000, 8000], height_mm: 2650}
places:
  # labelled places (the clustering experiment): look-alikes on purpose
  corridor-west-east:   [1000, 5500, 0]
  door-r1-view:         [2000, 5500, 270]
  door-r2-view:         [6000, 5500, 270]
  door-r3-view:         [10000, 5500, 270]
  door-r4-view:         [2000, 6000, 90]
  door-r5-view:         [6000, 6000, 90]
  corridor-east-west:   [11500, 6000, 180]
  r1-desk:              [2500, 2500, 180]
  r2-desk:              [6500, 2500, 180]
  r3-whiteboard:        [10000, 3500, 270]
  r4-counter:           [1500, 8000, 90]
  r5-window:            [6000, 9500, 90]
  r6-shelves:           [10000, 8500, 90]
  hall-entrance-west:   [12500, 5500, 0]
  hall-reception:       [14500, 2500, 0]
  hall-sofa:            [14000, 7500, 90]
  hall-windows:         [16500, 5500, 0]
  # navigation scenarios: starts and goals
  r1-start:             [1000, 1000, 90]
  r4-start:             [1500, 9500, 270]
  r2-start:             [6500, 1000, 0]
  r5-start:             [5000, 8000, 0]
  hall-start:           [13000, 10000, 270]
  r3-goal:              [8500, 1500, 0]
  r6-goal:              [11000, 9500, 0]

labelled_places: [corridor-west-east, door-r1-view, door-r2-view, door-r3-view, door-r4-view, door-r5-view,
                  corridor-east-west, r1-desk, r2-desk, r3-whiteboard, r4-counter, r5-window, r6-shelves,
                  hall-entrance-west, hall-reception, hall-sofa, hall-windows]

scenarios:
  - {name: office-to-office, starts: [r1-start], goal: r2-desk}               # R1 -> R2, the look-alike office next door
  - {name: kitchen-to-hall, starts: [r4-start], goal: hall-sofa}             # the corridor's whole length
  - {name: hall-to-meeting, starts: [hall-entrance-west, hall-start], goal: r3-goal}   # by the hall door or the corridor
  - {name: across-the-corridor, starts: [r2-start], goal: r5-window}         # R2 -> R5, doors facing each other
  - {name: office-to-storage, starts: [r5-start], goal: r6-goal}             # R5 -> R6 by the corridor or the hall
  - {name: back-to-the-desk, starts: [corridor-east-west, hall-reception], goal: r1-desk}
