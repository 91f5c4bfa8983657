<?xml version="1.0" encoding="UTF-8" ?>
<!--
  Fast DDS profile of the rig suite: every node of the suite points Fast DDS at this file
  unless FASTRTPS_DEFAULT_PROFILES_FILE or FASTDDS_DEFAULT_PROFILES_FILE is already set
  (rig_tools.dds_profile). If you use a profile of your own, copy the two writer settings
  below into it.

  Why: a reliable writer holds its lock while its process's shared-memory receive thread
  handles a reader's ACKNACK, and that takes time in proportion to the samples acknowledged
  (about 1.3 us per sample on the 2-core test VM). With Fast DDS's defaults a 1 kHz stream of
  129-byte messages is acknowledged about every 512 samples (a heartbeat piggybacked on the
  data every 64 KiB), so every ~0.5 s the simulator's publish blocked for 0.5 - 1 ms and the
  frame ran late. A heartbeat every 200 ms acknowledges at most ~200 samples at a time (lock
  held ~0.25 ms). Not shorter: each heartbeat also makes a lagging reader ask for what it
  missed, and with 50 ms a lagging deep-history test subscriber was repaired so often that a
  lockstep run stalled (docs/rig_sim.md, "Acknowledgements").
  Only the writer's side matters; readers answer heartbeats as the protocol says.
-->
<dds xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <profiles>
    <data_writer profile_name="rig_default_writer" is_default_profile="true">
      <qos>
        <disable_heartbeat_piggyback>true</disable_heartbeat_piggyback>
      </qos>
      <times>
        <heartbeatPeriod>
          <sec>0</sec>
          <nanosec>200000000</nanosec>
        </heartbeatPeriod>
      </times>
    </data_writer>
  </profiles>
</dds>
