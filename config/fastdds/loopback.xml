<?xml version="1.0" encoding="UTF-8"?>
<!--
  xr_planner_ros: Fast DDS profile that keeps the sockets on loopback.

  Used by xr-demo, closed_loop.launch.py (loopback_only:=true) and the tests,
  through FASTRTPS_DEFAULT_PROFILES_FILE (Fast DDS 2.x, ROS 2 Jazzy) and
  FASTDDS_DEFAULT_PROFILES_FILE (Fast DDS 3.x), with
  ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST: every receiving socket is then on
  127.0.0.1, and rmw_fastrtps's own UDPv4 transport (which it adds under
  LOCALHOST, without an interface allowlist) keeps only its send sockets on
  0.0.0.0 and the interface addresses. With SYSTEM_DEFAULT instead
  (XR_PLANNER_LOOPBACK_PROFILE=strict) the rmw adds nothing and every socket
  is on 127.0.0.1. See docs/network.md.

  - Transports: shared memory, and UDPv4 on the loopback interface only
    (allowlist 127.0.0.1); no built-in transports, no UDPv6.
  - Discovery: unicast on 127.0.0.1, no multicast locator; the initial
    peers are 127.0.0.1 for participant ids 0 to 31 (the range rmw_fastrtps
    uses for LOCALHOST), so these participants and those started with
    ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST discover each other.
  - User data: unicast on 127.0.0.1.
-->
<dds xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <profiles>
    <transport_descriptors>
      <transport_descriptor>
        <transport_id>xr_loopback_shm</transport_id>
        <type>SHM</type>
      </transport_descriptor>
      <transport_descriptor>
        <transport_id>xr_loopback_udpv4</transport_id>
        <type>UDPv4</type>
        <maxInitialPeersRange>32</maxInitialPeersRange>
        <interfaces>
          <allowlist>
            <interface name="127.0.0.1"/>
          </allowlist>
        </interfaces>
      </transport_descriptor>
    </transport_descriptors>
    <participant profile_name="xr_planner_loopback" is_default_profile="true">
      <rtps>
        <useBuiltinTransports>false</useBuiltinTransports>
        <userTransports>
          <transport_id>xr_loopback_shm</transport_id>
          <transport_id>xr_loopback_udpv4</transport_id>
        </userTransports>
        <builtin>
          <metatrafficUnicastLocatorList>
            <locator>
              <udpv4>
                <address>127.0.0.1</address>
              </udpv4>
            </locator>
          </metatrafficUnicastLocatorList>
          <initialPeersList>
            <locator>
              <udpv4>
                <address>127.0.0.1</address>
              </udpv4>
            </locator>
          </initialPeersList>
        </builtin>
        <defaultUnicastLocatorList>
          <locator>
            <udpv4>
              <address>127.0.0.1</address>
            </udpv4>
          </locator>
        </defaultUnicastLocatorList>
      </rtps>
    </participant>
  </profiles>
</dds>
