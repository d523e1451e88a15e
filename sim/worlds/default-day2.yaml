# "Another day" in the thesis arena (section 5.1): the chairs of the lab stand
# elsewhere and the artificial obstacles inside the arena were moved.
base: default
move:
  chair-1: {to: [-2000, 3300], rotate_deg: 35}
  chair-2: {to: [-1100, 5000], rotate_deg: -60}
  chair-3: {to: [4700, -900], rotate_deg: 80}
  chair-4: {to: [6100, 3900], rotate_deg: -45}
  table-se: {by: [-600, 0]}
  box-1: {to: [1500, 2500], rotate_deg: 20}
  box-2: {to: [2500, 1500]}
