family: measure_stiffness_single
task: measure_stiffness
params: {OBJ1: object}
constraints:
  - {type: UNIQUE, target: OBJ1}
  - {type: IS, target: OBJ1, flag: pickupable}
program: [scene, "filter:OBJ1", query_stiffness]
texts:
  - "How hard is the <OBJ1>?"
  - "Measure the stiffness of the <OBJ1>."
  - "Squeeze the <OBJ1> and tell me how stiff it is."
