family: stack_order
task: stack
params: {OBJ1: object}
constraints:
  - {type: NON_UNIQUE, target: OBJ1}
  - {type: IS, target: OBJ1, flag: pickupable}
  - {type: VALID_STACK}
program: [scene, "filter:OBJ1", "order_weight[ascending]", stack]
texts:
  - "Stack [all] [the] <OBJ1> from heaviest to lightest."
  - "Stack [all] the <OBJ1> with the heaviest at the bottom."
  - "Put [all] the <OBJ1> in a stack, heaviest at the bottom [and lightest on top]."
