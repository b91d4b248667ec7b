family: pick_up_weight
task: pick_up
params: {OBJ1: object, WS1: weight_specifier}
constraints:
  - {type: NON_UNIQUE, target: OBJ1}
  - {type: IS, target: OBJ1, flag: pickupable}
program: [scene, "filter:OBJ1", "filter_weight[<WS1>]", pick_up]
texts:
  - "Pick up the <WS1> of [all] [the] <OBJ1>."
  - "Lift the <WS1> of the <OBJ1>."
  - "Grab the <WS1> one of the <OBJ1>."
  - "Of [all] the <OBJ1>, pick up the <WS1> one."
