# a list, not a mapping
- name: x
- robot: y
