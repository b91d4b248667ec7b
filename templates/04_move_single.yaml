family: move_single
task: move
params: {OBJ1: object, TP1: table_part}
constraints:
  - {type: UNIQUE, target: OBJ1}
  - {type: IS, target: OBJ1, flag: pickupable}
  - {type: NOT_TP, target: OBJ1, part: TP1}
program: [scene, "filter:OBJ1", "move_to[<TP1>]"]
texts:
  - "Move the <OBJ1> to the <TP1> part of the table."
  - "Place the <OBJ1> on the <TP1> part of the table."
  - "Put the <OBJ1> on the <TP1> [side] [of the table]."
  - "Take the <OBJ1> over to the <TP1> half of the table."
