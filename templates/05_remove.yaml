family: remove
task: move
params: {OBJ1: object, TP1: table_part}
constraints:
  - {type: NON_UNIQUE, target: OBJ1}
  - {type: IS, target: OBJ1, flag: pickupable}
program: [scene, "filter_table_part[<TP1>]", "filter:OBJ1", "move_to[opposite:<TP1>]"]
texts:
  - "Remove [all] [the] <OBJ1> from the <TP1> part of the table."
  - "Clear the <TP1> part of the table of [all] <OBJ1>."
  - "Clean the <TP1> [side] [of the table] from [all] [the] <OBJ1>."
  - "Take [all] the <OBJ1> off the <TP1> half of the table."
