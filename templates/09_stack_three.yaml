family: stack_three
task: stack
params: {OBJ1: object, OBJ2: object, OBJ3: object}
constraints:
  - {type: UNIQUE, target: OBJ1}
  - {type: IS, target: OBJ1, flag: stackable}
  - {type: UNIQUE, target: OBJ2}
  - {type: IS, target: OBJ2, flag: stackable}
  - {type: IS, target: OBJ2, flag: stack_base}
  - {type: UNIQUE, target: OBJ3}
  - {type: IS, target: OBJ3, flag: stack_base}
  - {type: VALID_STACK}
program: [scene, "filter:OBJ1", scene, "filter:OBJ2", scene, "filter:OBJ3", stack]
texts:
  - "Stack the <OBJ1> on [top of] the <OBJ2> on [top of] the <OBJ3>."
  - "Place the <OBJ1> on the <OBJ2> and [then] the <OBJ2> on the <OBJ3>."
  - "Build a stack: the <OBJ1> on the <OBJ2> on the <OBJ3>."
