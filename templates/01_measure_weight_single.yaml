family: measure_weight_single
task: measure_weight
params: {OBJ1: object}
constraints:
  - {type: UNIQUE, target: OBJ1}
  - {type: IS, target: OBJ1, flag: pickupable}
program: [scene, "filter:OBJ1", query_weight]
texts:
  - "Measure the weight of the <OBJ1>."
  - "What is the weight of the <OBJ1>?"
  - "How much does the <OBJ1> weigh?"
  - "[Please] weigh the <OBJ1> [for me]."
