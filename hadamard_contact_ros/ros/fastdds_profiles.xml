<?xml version="1.0" encoding="UTF-8" ?>
<!--
  Fast DDS defaults of every node process of hadamard_contact_ros (hadamard_contact_ros/ros/middleware.py
  names this file in FASTRTPS_DEFAULT_PROFILES_FILE before rclpy.init, unless that variable is set already).
  rmw_fastrtps still applies each topic's ROS QoS on top; only what is written here differs from the
  Fast DDS defaults.

  nackSupressionDuration (default 0): a reliable writer arms a per-reader timer at every sample it sends
  and, with 0, the event thread runs it at once, i.e. one event-thread wake-up per sample and reader (14 per
  step in the bilateral controller, measured). The timer only turns "just sent" samples into ones a NACK may
  ask for again; at 100 ms it fires at most 10 times a second per reader. A reader asks for missing
  samples when it gets a heartbeat: with every sample from a writer whose history is full (every
  transient-local writer of the package, see ros/qos.py), else every heartbeatPeriod. A repair therefore
  comes 100 ms or more after the sample was sent, well within the 1 s that a 1000-sample history holds at
  1 kHz.

  heartbeatPeriod (default 3 s): at the end of a run no sample carries a heartbeat any more, so what a busy
  recorder's shared-memory port dropped of the last samples is repaired only at the periodic heartbeat.
  With 3 s, a side process that waits 5 s for its acknowledgements (ros/runtime.py ACK_TIMEOUT) got one or
  two tries, and once, with both cores busy, exited with 470 steps of three topics never recorded. At
  100 ms it gets about fifty; the cost is ten heartbeats a second per writer and reader.
-->
<profiles xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <data_writer profile_name="hadamard_contact_ros_writer" is_default_profile="true">
    <times>
      <heartbeatPeriod>
        <sec>0</sec>
        <nanosec>100000000</nanosec>
      </heartbeatPeriod>
      <nackSupressionDuration>
        <sec>0</sec>
        <nanosec>100000000</nanosec>
      </nackSupressionDuration>
    </times>
  </data_writer>
</profiles>
