name: spatial-baxter-wall
description: >-
  The baxter-wall scenario with the box moved over a grid in x, y, z (offsets from its
  pose [0.78, 0, 0.05] m) and turned about the vertical; methods exact and paper.
scenario: baxter-wall
methods: [exact, paper]
vary:
  pose:
    grid:
      x: {start: -0.06, stop: 0.06, num: 3}       # m
      y: {start: -0.06, stop: 0.06, num: 3}       # m
      z: {start: -0.04, stop: 0.08, num: 3}       # m
      rz: {start: -0.2, stop: 0.2, num: 3}        # rad
chunk_size: 16
