family: pick_up_stiffness
task: pick_up
params: {OBJ1: object, SS1: stiffness_specifier}
constraints:
  - {type: NON_UNIQUE, target: OBJ1}
  - {type: IS, target: OBJ1, flag: pickupable}
program: [scene, "filter:OBJ1", "filter_stiffness[<SS1>]", pick_up]
texts:
  - "Pick up the <SS1> of [all] [the] <OBJ1>."
  - "Lift the <SS1> one of the <OBJ1>."
