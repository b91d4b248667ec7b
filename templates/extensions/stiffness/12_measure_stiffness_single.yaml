family: measure_stiffness_single
task: measure_stiffness
params: {OBJ1: object}
constraints:
  - {type: UNIQUE, target: OBJ1}
  - {type: IS, target: OBJ1, flag: pickupable}
program: [scene, "filter:OBJ1", query_stiffness]
# the squeeze's 15 % tolerance spans a sixth of one material's spread of stiffness, so a guess from appearance
# would pass about 16 % of these queries where the balancing allows 4.5 % (docs/performance.md)
profiles: [muble]
why: "a guess from appearance lands within the squeeze's 15 % tolerance about 16 % of the time"
texts:
  - "How hard is the <OBJ1>?"
  - "Measure the stiffness of the <OBJ1>."
  - "Squeeze the <OBJ1> and tell me how stiff it is."
