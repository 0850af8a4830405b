name: bad_syntax
robot: {master: {mass: 0.2, damping: 5.0}
  slave: [unclosed
