<?xml version="1.0" encoding="UTF-8"?>
<!--
  Fast DDS participant defaults for the diseil_ros nodes, used unless FASTRTPS_DEFAULT_PROFILES_FILE
  or FASTDDS_DEFAULT_PROFILES_FILE names another file (diseil_ros.nodes.runtime.ros_environment).

  A participant announces itself a few times when it starts and then every leaseAnnouncement
  (Fast DDS default: 3 s). On this machine the first announcements between a node that had just
  started and the coordinator often did not lead to discovery, and the coordinator saw the
  node's services only at the next periodic announcement: 1.3-1.7 s after the node was ready,
  in two runs out of three. Announcing every 0.5 s bounds that wait; on loopback with seven
  participants the extra traffic is a few hundred small datagrams a second.
-->
<profiles xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <participant profile_name="diseil_ros_participant" is_default_profile="true">
    <rtps>
      <builtin>
        <discovery_config>
          <leaseAnnouncement>
            <sec>0</sec>
            <nanosec>500000000</nanosec>
          </leaseAnnouncement>
        </discovery_config>
      </builtin>
    </rtps>
  </participant>
</profiles>
