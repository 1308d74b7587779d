name: planar-workspace
description: >-
  The paper's planar-collision-avoidance scenario with the box moved over a grid in x, y
  and its angle (offsets from its pose [0, 0.7, 0]); methods exact and paper.
scenario: planar-collision-avoidance
methods: [exact, paper]
vary:
  pose:
    grid:
      x: {start: -0.25, stop: 0.25, num: 51}      # m
      y: {start: -0.25, stop: 0.15, num: 41}      # m
      angle: {start: -0.4, stop: 0.4, num: 9}     # rad
  compliance_scale: [1.0]
chunk_size: 4096
