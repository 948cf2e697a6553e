"""The assistant as a ROS 1 node between the pilot and the vehicle (optional).

* :mod:`~autocomplete3d.ros.presets`: the topics of each setup (``tum_simulator``, ``mavros``)
  as a frozen :class:`~autocomplete3d.ros.presets.Topics`, every name overridable by a ROS
  private parameter.
* :mod:`~autocomplete3d.ros.convert`: pure conversions between ROS messages and the
  assistant's ``Command`` / ``VehicleState`` (REP-103: world ENU, body FLU), the Joy mapping,
  the markers and the state JSON; no master needed.
* :mod:`~autocomplete3d.ros.node`: the rospy node (``autocomplete3d ros``).

ROS 1 comes from Debian (``apt-get install ros-core python3-rospy ...``); rospy is pure Python
in ``/usr/lib/python3/dist-packages``, which :func:`~autocomplete3d.ros.env.import_ros` puts on
``sys.path`` (after the venv's own paths) only when ``import rospy`` fails. Nothing outside
this package imports rospy, and importing this package does not.
"""
