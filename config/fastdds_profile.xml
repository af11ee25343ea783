<?xml version="1.0" encoding="UTF-8"?>
<!--
  Fast DDS defaults for the diseil_ros nodes, used unless FASTRTPS_DEFAULT_PROFILES_FILE or
  FASTDDS_DEFAULT_PROFILES_FILE names another file (diseil_ros.nodes.workarounds.discovery).

  Loopback only. Every participant has one transport, UDPv4 with an interface whitelist of
  127.0.0.1, and no built-in transports (so no shared-memory transport either). Without the
  whitelist Fast DDS 2.14 binds its sockets to 0.0.0.0 and to the machine's external address
  even with ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST. To run the graph across hosts, name a
  profile of your own (README, "Across hosts").

  No data sharing. Fast DDS maps a /dev/shm segment per writer and reader for its zero-copy
  data sharing whatever the transport; it is off here, so the nodes keep nothing in /dev/shm.

  Discovery. A participant announces itself a few times when it starts and then every
  leaseAnnouncement (Fast DDS default: 3 s). On this machine the first announcements between
  a node that had just started and the coordinator often did not lead to discovery, and the
  coordinator saw the node's services only at the next periodic announcement: 1.3-1.7 s after
  the node was ready, in two runs out of three. Announcing every 0.5 s bounds that wait. A
  participant that stops announcing (a killed node) is dropped after leaseDuration (Fast DDS
  default: 20 s); 5 s lets the coordinator restart a dead node without waiting 20 s for its
  ghost endpoints to go.
-->
<profiles xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <transport_descriptors>
    <transport_descriptor>
      <transport_id>diseil_ros_loopback</transport_id>
      <type>UDPv4</type>
      <interfaceWhiteList>
        <address>127.0.0.1</address>
      </interfaceWhiteList>
      <maxInitialPeersRange>64</maxInitialPeersRange>
    </transport_descriptor>
  </transport_descriptors>
  <participant profile_name="diseil_ros_participant" is_default_profile="true">
    <rtps>
      <userTransports>
        <transport_id>diseil_ros_loopback</transport_id>
      </userTransports>
      <useBuiltinTransports>false</useBuiltinTransports>
      <builtin>
        <metatrafficUnicastLocatorList>
          <locator><udpv4><address>127.0.0.1</address></udpv4></locator>
        </metatrafficUnicastLocatorList>
        <initialPeersList>
          <locator><udpv4><address>127.0.0.1</address></udpv4></locator>
        </initialPeersList>
        <discovery_config>
          <leaseDuration>
            <sec>5</sec>
          </leaseDuration>
          <leaseAnnouncement>
            <sec>0</sec>
            <nanosec>500000000</nanosec>
          </leaseAnnouncement>
        </discovery_config>
      </builtin>
    </rtps>
  </participant>
  <data_writer profile_name="diseil_ros_writer" is_default_profile="true">
    <qos>
      <data_sharing>
        <kind>OFF</kind>
      </data_sharing>
    </qos>
  </data_writer>
  <data_reader profile_name="diseil_ros_reader" is_default_profile="true">
    <qos>
      <data_sharing>
        <kind>OFF</kind>
      </data_sharing>
    </qos>
  </data_reader>
</profiles>
