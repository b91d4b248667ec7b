# YCB-VRB: 9 objects of the YCB-Video set, with the dimensions and masses published for the YCB object set
# (Calli et al., 2015) and their dominant colours. One size each (scale 1.0: weights are the real masses).
dataset: ycb-vrb
size_scales: {bigger: 1.0, smaller: 0.75}
objects:
  - {key: 002_master_chef_can, name: coffee can, shape: cylindrical, weight_g: 414, flags: [stack_base],
     geometry: {fn: cylinder, diameter: 0.102, height: 0.139}, material: metal, colour: blue, sizes: [large]}
  - {key: 003_cracker_box, name: cracker box, shape: cuboid, weight_g: 411, flags: [pickupable],
     geometry: {fn: box, length: 0.158, width: 0.06, height: 0.21}, material: cardboard, colour: red, sizes: [large]}
  - {key: 004_sugar_box, name: sugar box, shape: cuboid, weight_g: 514, flags: [pickupable],
     geometry: {fn: box, length: 0.089, width: 0.038, height: 0.175}, material: cardboard, colour: yellow, sizes: [medium-sized]}
  - {key: 005_tomato_soup_can, name: soup can, shape: cylindrical, weight_g: 349, flags: [stackable, pickupable],
     geometry: {fn: cylinder, diameter: 0.066, height: 0.101}, material: metal, colour: red, sizes: [medium-sized]}
  - {key: 006_mustard_bottle, name: mustard bottle, shape: irregularly shaped, weight_g: 603, flags: [pickupable],
     geometry: {fn: box, length: 0.085, width: 0.05, height: 0.175, lid_height: 0.03, lid: {colour: yellow, material: plastic}},
     material: plastic, colour: yellow, sizes: [medium-sized]}
  # tuna can (85 mm across) and pudding box (110 x 89 mm, lying flat) are wider than the Panda hand opens
  # (80 mm), so no top-down grasp holds them: neither pickupable nor stackable (they stay as distractors)
  - {key: 007_tuna_fish_can, name: tuna can, shape: cylindrical, weight_g: 171, flags: [],
     geometry: {fn: cylinder, diameter: 0.085, height: 0.033}, material: metal, colour: metallic, sizes: [small]}
  - {key: 008_pudding_box, name: pudding box, shape: cuboid, weight_g: 187, flags: [],
     geometry: {fn: box, length: 0.11, width: 0.089, height: 0.035}, material: cardboard, colour: brown, sizes: [small]}
  - {key: 024_bowl, name: bowl, shape: hemisphere, weight_g: 147, flags: [stackable, stack_base, pickupable],
     geometry: {fn: vessel, thickness: 0.004, profile: [[0.04, 0], [0.06, 0.012], [0.074, 0.032], [0.0795, 0.053]]},
     material: plastic, colour: red, sizes: [medium-sized]}
  - {key: 025_mug, name: mug, shape: cylindrical, weight_g: 118, flags: [stackable, pickupable],
     geometry: {fn: vessel, thickness: 0.004, profile: [[0.036, 0], [0.04, 0.082]],
                handle: {width: 0.012, reach: 0.03, bottom: 0.015, top: 0.07}},
     material: plastic, colour: red, sizes: [medium-sized]}
