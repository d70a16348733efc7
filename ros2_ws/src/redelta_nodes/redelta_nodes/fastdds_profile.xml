<?xml version="1.0" encoding="UTF-8" ?>
<!-- The Fast DDS profile of the redelta processes (redelta_nodes/runtime.py loads it unless
     FASTRTPS_DEFAULT_PROFILES_FILE is set; why: docs/robustness.md, "Every restart
     reconnects").
     - User data over UDPv4 only (defaultUnicastLocatorList): the readers announce no
       shared-memory locator, so no writer writes into shared memory.  After a peer killed
       with SIGKILL was restarted, a writer's publish() blocked for hundreds of milliseconds
       inside the shared-memory transport (bench/bench_restart.py, "probe"), and restarted nodes at
       times got nothing from their peers.  rmw_fastrtps installs its own transports under
       ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST (FASTDDS_BUILTIN_TRANSPORTS is not read); the
       locators are what a profile can choose.  An address left empty: every interface, so
       the profile serves several hosts as well as one.
     - A participant that stops announcing itself is forgotten after leaseDuration, before
       its restarted successor, which takes the same ports, is up: Fast DDS's 20 s default
       left the dead and the new participant side by side. -->
<dds xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <profiles>
    <participant profile_name="redelta" is_default_profile="true">
      <rtps>
        <defaultUnicastLocatorList>
          <locator>
            <udpv4/>
          </locator>
        </defaultUnicastLocatorList>
        <builtin>
          <discovery_config>
            <leaseDuration>
              <sec>2</sec>
            </leaseDuration>
            <leaseAnnouncement>
              <sec>0</sec>
              <nanosec>500000000</nanosec>
            </leaseAnnouncement>
          </discovery_config>
        </builtin>
      </rtps>
    </participant>
  </profiles>
</dds>
