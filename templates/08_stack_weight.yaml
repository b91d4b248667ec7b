family: stack_weight
task: stack
params: {OBJ1: object, WS1: weight_specifier, OBJ2: object}
constraints:
  - {type: NON_UNIQUE, target: OBJ1}
  - {type: IS, target: OBJ1, flag: stackable}
  - {type: UNIQUE, target: OBJ2}
  - {type: IS, target: OBJ2, flag: stack_base}
  - {type: VALID_STACK}
program: [scene, "filter:OBJ1", "filter_weight[<WS1>]", scene, "filter:OBJ2", stack]
texts:
  - "Stack the <WS1> of [all] [the] <OBJ1> on [top of] the <OBJ2>."
  - "Place the <WS1> of [all] [the] <OBJ1> on [top of] the <OBJ2>."
  - "Put the <WS1> of the <OBJ1> onto the <OBJ2>."
