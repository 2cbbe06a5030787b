<?xml version="1.0" encoding="UTF-8" ?>
<!--
  Fast DDS profile of a multi-host installation (docs/deployment.md), for every process of
  every host:  export FASTRTPS_DEFAULT_PROFILES_FILE=/path/to/config/dds/fastdds_multihost.xml
  - transports: UDPv4 only. No shared memory between hosts (and none between network
    namespaces of one machine, which share /dev/shm and would otherwise bypass the network).
  - reliable writers announce themselves (heartbeat) every 10 ms instead of Fast DDS's 3 s,
    and answer a NACK at once: a lost datagram of a lock-step topic is resent within ~10 ms
    plus a round trip, not seconds later (the lock-step run only slows down).
-->
<dds xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <profiles>
    <transport_descriptors>
      <transport_descriptor>
        <transport_id>his_udp4</transport_id>
        <type>UDPv4</type>
      </transport_descriptor>
    </transport_descriptors>
    <participant profile_name="his_multihost_participant" is_default_profile="true">
      <rtps>
        <userTransports>
          <transport_id>his_udp4</transport_id>
        </userTransports>
        <useBuiltinTransports>false</useBuiltinTransports>
      </rtps>
    </participant>
    <data_writer profile_name="his_multihost_writer" is_default_profile="true">
      <times>
        <heartbeatPeriod>
          <sec>0</sec>
          <nanosec>10000000</nanosec>
        </heartbeatPeriod>
        <nackResponseDelay>
          <sec>0</sec>
          <nanosec>0</nanosec>
        </nackResponseDelay>
      </times>
    </data_writer>
    <data_reader profile_name="his_multihost_reader" is_default_profile="true">
      <times>
        <heartbeatResponseDelay>
          <sec>0</sec>
          <nanosec>0</nanosec>
        </heartbeatResponseDelay>
      </times>
    </data_reader>
  </profiles>
</dds>
