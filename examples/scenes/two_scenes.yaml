# A YAML file may hold a list of scenes. Omitted fields take their defaults (white_table, white light,
# friction 0.9, yaw 0, description "<colour_name> <category>").
- id: lone-can
  split: custom
  target: red_can
  objects:
    - name: red_can
      category: can
      shape: {family: can, radius: 0.033, height: 0.12}
      color: [0.85, 0.12, 0.1, 1.0]
      color_name: red
      mass: 0.2
      pose: {x: 0.5, y: 0.0}
      attributes: [drink, container]
- id: ball-and-box-disco
  split: custom
  lighting: disco
  background: calibration_board
  target: orange_ball
  objects:
    - name: orange_ball
      category: ball
      shape: {family: sphere, radius: 0.035}
      color: [0.98, 0.5, 0.05, 1.0]
      color_name: orange
      texture: {pattern: checker, color2: [0.1, 0.1, 0.1, 1.0], period: 0.025}
      mass: 0.06
      friction: 1.0
      pose: {x: 0.45, y: -0.1}
      attributes: [toy, ball]
    - name: grey_tea_box
      category: box
      shape: {family: box, size: [0.1, 0.06, 0.14]}
      color: [0.55, 0.55, 0.55, 1.0]
      color_name: grey
      mass: 0.12
      pose: {x: 0.57, y: 0.1, yaw: 0.8}
      attributes: [food, drink]
      description: grey tea box
