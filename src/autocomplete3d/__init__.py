"""autocomplete3d: assisted drone teleoperation.

Recognise from joystick velocity commands that a pilot is orbiting a cylinder, a cone or a
box, fit the partial motion to a helix and complete the orbit autonomously.
"""

__version__ = "0.1.0"
