"""NICO's physical LED face: the driver, its firmware's protocol and an emulator of it.

- :mod:`nicosim.robot.face`: :class:`~nicosim.robot.face.NicoFace`, the pyserial driver;
  ``set_expression(code)`` lights the LEDs the simulated head lights for the same code.
- :mod:`nicosim.robot.protocol`: the firmware's commands, replies and timing.
- :mod:`nicosim.robot.routing`: which firmware display shows which panel, turned how (a TOML
  panel file), and the calibration pattern that finds it out.
- :mod:`nicosim.robot.emulator`: the firmware on a pseudo-terminal, paced at the baud rate.
- :mod:`nicosim.robot.errors`: the errors, each naming the port.
"""
