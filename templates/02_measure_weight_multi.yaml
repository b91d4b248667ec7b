family: measure_weight_multi
task: measure_weight
params: {OBJ1: object}
constraints:
  - {type: NON_UNIQUE, target: OBJ1}
  - {type: IS, target: OBJ1, flag: pickupable}
program: [scene, "filter:OBJ1", query_weight]
texts:
  - "Measure the weight of [all] [the] <OBJ1>."
  - "What is the weight of [all] [the] <OBJ1>?"
  - "How much do [all] the <OBJ1> weigh?"
  - "Weigh [each of] the <OBJ1> on the table."
