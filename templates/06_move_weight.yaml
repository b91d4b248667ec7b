family: move_weight
task: move
params: {OBJ1: object, WS1: weight_specifier, TP1: table_part}
constraints:
  - {type: NON_UNIQUE, target: OBJ1}
  - {type: IS, target: OBJ1, flag: pickupable}
  - {type: GOAL_NOT_DONE}
program: [scene, "filter:OBJ1", "filter_weight[<WS1>]", "move_to[<TP1>]"]
texts:
  - "Move the <WS1> of [all] [the] <OBJ1> to the <TP1> part of the table."
  - "Place the <WS1> of [all] [the] <OBJ1> on the <TP1> part of the table."
  - "Put the <WS1> of the <OBJ1> on the <TP1> [side] [of the table]."
