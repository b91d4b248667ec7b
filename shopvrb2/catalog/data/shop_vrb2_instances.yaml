# Held-out object instances (generalisation level 4, docs/levels.md): new procedural variants of the
# SHOP-VRB2 categories, with other proportions and handles. They exist only in the object set
# 'shop-vrb2-instances' (the 26 SHOP-VRB2 models plus these), which only the heldout_instances level split
# draws from: no train, val or test scene can hold one. Fields as in shop_vrb2.yaml (docs/catalog.md).
dataset: shop-vrb2-instances
size_scales: {bigger: 0.6, smaller: 0.45}
objects:
  - {key: heldout_mug1, name: mug, shape: cylindrical, weight_g: 170, flags: [stackable, pickupable],
     geometry: {fn: vessel, thickness: 0.005, profile: [[0.037, 0], [0.041, 0.085]],
                handle: {width: 0.014, reach: 0.032, bottom: 0.016, top: 0.072}},
     material: ceramic, colour: palette, sizes: [medium-sized]}
  - {key: heldout_mug2, name: mug, shape: cylindrical, weight_g: 150, flags: [stackable, pickupable],
     geometry: {fn: vessel, thickness: 0.005, profile: [[0.032, 0], [0.036, 0.11]],
                handle: {width: 0.011, reach: 0.026, bottom: 0.03, top: 0.09}},
     material: ceramic, colour: white, sizes: [medium-sized]}
  - {key: heldout_bowl1, name: bowl, shape: hemisphere, weight_g: 290, flags: [stackable, stack_base, pickupable],
     geometry: {fn: vessel, thickness: 0.005, profile: [[0.042, 0], [0.06, 0.012], [0.07, 0.03], [0.075, 0.05]]},
     material: ceramic, colour: white, alternative: {material: plastic, colour: palette}, sizes: [medium-sized]}
  - {key: heldout_glass1, name: glass, shape: cylindrical, weight_g: 120, flags: [stackable, pickupable],
     geometry: {fn: vessel, thickness: 0.0035, profile: [[0.026, 0], [0.038, 0.13]]},
     material: glass, colour: transparent, alternative: {material: plastic, colour: palette}, sizes: [medium-sized]}
  - {key: heldout_plate1, name: plate, shape: flat, weight_g: 420, flags: [stack_base],
     geometry: {fn: vessel, thickness: 0.005, profile: [[0.06, 0], [0.085, 0.01], [0.1, 0.02]]},
     material: ceramic, colour: palette, sizes: [medium-sized]}
  - {key: heldout_soda_can1, name: soda can, shape: cylindrical, weight_g: 220, flags: [stackable, pickupable],
     geometry: {fn: cylinder, diameter: 0.058, height: 0.145},
     material: metal, colour: palette, sizes: [medium-sized]}
  - {key: heldout_thermos1, name: thermos, shape: cylindrical, weight_g: 420, flags: [pickupable],
     geometry: {fn: cylinder, diameter: 0.068, height: 0.24, cap_height: 0.05, cap_diameter: 0.06, cap: {colour: white, material: plastic}},
     material: metal, colour: palette, sizes: [medium-sized]}
  - {key: heldout_food_box1, name: food box, shape: cuboid, weight_g: 360, flags: [stack_base],
     geometry: {fn: box, length: 0.14, width: 0.09, height: 0.09, lid_height: 0.015, lid: {colour: black, material: plastic}},
     material: plastic, colour: palette, sizes: [medium-sized]}
  - {key: heldout_wine_glass1, name: wine glass, shape: irregularly shaped, weight_g: 185, flags: [pickupable],
     geometry: {fn: vessel, thickness: 0.003, profile: [[0.012, 0], [0.033, 0.03], [0.037, 0.07], [0.033, 0.095]],
                stem: {foot_radius: 0.034, foot_height: 0.004, stem_radius: 0.005, stem_height: 0.09}},
     material: glass, colour: transparent, sizes: [medium-sized]}
  - {key: heldout_chopping_board1, name: chopping board, shape: irregularly shaped, weight_g: 700, flags: [stack_base],
     geometry: {fn: paddle, length: 0.26, width: 0.16, thickness: 0.018, handle_length: 0.09, handle_width: 0.035},
     material: wooden, colour: brown, sizes: [large]}
