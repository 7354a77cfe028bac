<?xml version="1.0" encoding="UTF-8" ?>
<!--
The graph's Fast DDS profile (traction_bringup.processes.ros_isolation_env sets FASTRTPS_DEFAULT_PROFILES_FILE
to it unless it is set already). Every writer heartbeats every 50 ms instead of Fast DDS's 3 s: a reliable
reader acknowledges what it has on a heartbeat, so a 1 kHz writer's KEEP_LAST history no longer fills with
unacknowledged samples between heartbeats (each publish then removing one), and a lost sample is repaired
within 50 ms rather than holding every later one back for up to 3 s.
-->
<profiles xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <data_writer profile_name="traction_writer" is_default_profile="true">
    <times>
      <heartbeatPeriod>
        <sec>0</sec>
        <nanosec>50000000</nanosec>
      </heartbeatPeriod>
    </times>
  </data_writer>
</profiles>
