<?xml version="1.0" encoding="UTF-8"?>
<!-- Fast DDS profile that keeps every packet on 127.0.0.1: the only transport is UDPv4 on the
     loopback interface (no shared memory, no other interface, so no multicast off this
     machine). Used by sracomp's ROS 2 tests, CI and `sracomp ros2 sim` (rclio.loopback_env). -->
<dds xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <profiles>
    <transport_descriptors>
      <transport_descriptor>
        <transport_id>sracomp_loopback_udp</transport_id>
        <type>UDPv4</type>
        <interfaceWhiteList>
          <address>127.0.0.1</address>
        </interfaceWhiteList>
      </transport_descriptor>
    </transport_descriptors>
    <participant profile_name="sracomp_loopback" is_default_profile="true">
      <rtps>
        <userTransports>
          <transport_id>sracomp_loopback_udp</transport_id>
        </userTransports>
        <useBuiltinTransports>false</useBuiltinTransports>
      </rtps>
    </participant>
  </profiles>
</dds>
