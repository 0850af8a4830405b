name: dup
environments:
  - {stiffness: 300.0, damping: 2.0}
joints:
  - name: insertion
    robot: {master: {mass: 0.2, damping: 1.0}, slave: {mass: 0.7, damping: 1.2}}
    controller: {gains: {k: 500.0, w0: 75.4}}
  - name: insertion
    robot: {master: {mass: 0.2, damping: 1.0}, slave: {mass: 0.7, damping: 1.2}}
    controller: {gains: {k: 500.0, w0: 75.4}}
