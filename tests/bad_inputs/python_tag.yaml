# yaml.load (not safe_load) would run this command; the loader must refuse the tag.
name: python_tag
robot: !!python/object/apply:os.system ["echo SYNTH-PWNED"]
controller:
  gains: {k: 1000.0, w0: 75.4}
environments:
  - {stiffness: 300.0}
