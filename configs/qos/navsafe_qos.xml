<?xml version="1.0" encoding="UTF-8" ?>
<!--
  navsafe QoS profiles (Fast DDS 2.9 XML). The server and the clients load
  this file (NAVSAFE_QOS_FILE or the config's dds.qos_file overrides the path)
  and create every participant, writer and reader from a profile here: no QoS
  is set in code except the partition (experiment / server, from the config)
  and the discovery server address. docs/protocol.md explains each choice.

  Sizing: a server hosts up to 64 envs (keyed instances per topic); a client
  may drive several servers; readers of shared topics (status, episode events,
  world state) see up to 1024 instances (e.g. 16 envs x 64 servers). Fast
  DDS's default max_instances is 10, which would stall a 16-env lockstep.
-->
<dds xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <profiles>
    <transport_descriptors>
      <!-- Shared memory: data between processes on one host. -->
      <transport_descriptor>
        <transport_id>navsafe_shm</transport_id>
        <type>SHM</type>
        <segment_size>2097152</segment_size>
        <port_queue_capacity>512</port_queue_capacity>
      </transport_descriptor>
      <!-- UDPv4 on every interface: discovery, and data between hosts. A
           probe range of 32 participant ids per initial peer lets up to 32
           participants of one domain find each other on a host without
           multicast (private network namespaces have none on lo). -->
      <transport_descriptor>
        <transport_id>navsafe_udp</transport_id>
        <type>UDPv4</type>
        <maxInitialPeersRange>32</maxInitialPeersRange>
        <sendBufferSize>1048576</sendBufferSize>
        <receiveBufferSize>1048576</receiveBufferSize>
      </transport_descriptor>
      <!-- UDPv4 on loopback only (tests, single-host benchmarks). -->
      <transport_descriptor>
        <transport_id>navsafe_udp_lo</transport_id>
        <type>UDPv4</type>
        <maxInitialPeersRange>32</maxInitialPeersRange>
        <sendBufferSize>1048576</sendBufferSize>
        <receiveBufferSize>1048576</receiveBufferSize>
        <interfaceWhiteList>
          <address>127.0.0.1</address>
        </interfaceWhiteList>
      </transport_descriptor>
    </transport_descriptors>

    <!-- ============================ participants ======================== -->
    <!-- Default: shared memory + UDP (set explicitly: with Fast DDS's builtin
         transports a BEST_EFFORT writer sent everything over UDP).
         Lease 3 s (Fast DDS's default, 20 s, makes a dead peer slow to
         notice), announcements every 1 s; initial peers on loopback. -->
    <participant profile_name="navsafe.participant.shm_udp">
      <rtps>
        <name>navsafe</name>
        <useBuiltinTransports>false</useBuiltinTransports>
        <userTransports>
          <transport_id>navsafe_shm</transport_id>
          <transport_id>navsafe_udp</transport_id>
        </userTransports>
        <builtin>
          <discovery_config>
            <leaseDuration><sec>3</sec><nanosec>0</nanosec></leaseDuration>
            <leaseAnnouncement><sec>1</sec><nanosec>0</nanosec></leaseAnnouncement>
            <initialAnnouncements>
              <count>5</count>
              <period><sec>0</sec><nanosec>100000000</nanosec></period>
            </initialAnnouncements>
          </discovery_config>
          <initialPeersList>
            <locator><udpv4><address>127.0.0.1</address></udpv4></locator>
          </initialPeersList>
        </builtin>
      </rtps>
    </participant>

    <!-- UDP only (hosts without a shared /dev/shm, containers). -->
    <participant profile_name="navsafe.participant.udp">
      <rtps>
        <name>navsafe</name>
        <useBuiltinTransports>false</useBuiltinTransports>
        <userTransports>
          <transport_id>navsafe_udp</transport_id>
        </userTransports>
        <builtin>
          <discovery_config>
            <leaseDuration><sec>3</sec><nanosec>0</nanosec></leaseDuration>
            <leaseAnnouncement><sec>1</sec><nanosec>0</nanosec></leaseAnnouncement>
            <initialAnnouncements>
              <count>5</count>
              <period><sec>0</sec><nanosec>100000000</nanosec></period>
            </initialAnnouncements>
          </discovery_config>
          <initialPeersList>
            <locator><udpv4><address>127.0.0.1</address></udpv4></locator>
          </initialPeersList>
        </builtin>
      </rtps>
    </participant>

    <!-- Shared memory + UDP bound to loopback only (tests: nothing leaves the
         host). -->
    <participant profile_name="navsafe.participant.loopback">
      <rtps>
        <name>navsafe</name>
        <useBuiltinTransports>false</useBuiltinTransports>
        <userTransports>
          <transport_id>navsafe_shm</transport_id>
          <transport_id>navsafe_udp_lo</transport_id>
        </userTransports>
        <builtin>
          <discovery_config>
            <leaseDuration><sec>3</sec><nanosec>0</nanosec></leaseDuration>
            <leaseAnnouncement><sec>1</sec><nanosec>0</nanosec></leaseAnnouncement>
            <initialAnnouncements>
              <count>5</count>
              <period><sec>0</sec><nanosec>100000000</nanosec></period>
            </initialAnnouncements>
          </discovery_config>
          <initialPeersList>
            <locator><udpv4><address>127.0.0.1</address></udpv4></locator>
          </initialPeersList>
        </builtin>
      </rtps>
    </participant>

    <!-- Fast DDS Discovery Server client (multi-host setups): run
         `fast-discovery-server -i 0 -l <ip> -p <port>`; the code replaces the
         locator below with dds.discovery_server / NAVSAFE_DISCOVERY_SERVER.
         The prefix is that of server id 0. -->
    <participant profile_name="navsafe.participant.discovery">
      <rtps>
        <name>navsafe</name>
        <useBuiltinTransports>false</useBuiltinTransports>
        <userTransports>
          <transport_id>navsafe_shm</transport_id>
          <transport_id>navsafe_udp</transport_id>
        </userTransports>
        <builtin>
          <discovery_config>
            <discoveryProtocol>CLIENT</discoveryProtocol>
            <discoveryServersList>
              <RemoteServer prefix="44.53.00.5f.45.50.52.4f.53.49.4d.41">
                <metatrafficUnicastLocatorList>
                  <locator><udpv4><address>127.0.0.1</address><port>11811</port></udpv4></locator>
                </metatrafficUnicastLocatorList>
              </RemoteServer>
            </discoveryServersList>
            <leaseDuration><sec>3</sec><nanosec>0</nanosec></leaseDuration>
            <leaseAnnouncement><sec>1</sec><nanosec>0</nanosec></leaseAnnouncement>
          </discovery_config>
        </builtin>
      </rtps>
    </participant>

    <!-- ======================= lockstep data topics ===================== -->
    <!-- Observation / Action, keyed by (server id, env id): RELIABLE (a lost
         sample would stall the lockstep until its timeout), KEEP_LAST 8 per
         instance (at most 2 observations per env are in flight: a final one
         and the next episode's first), VOLATILE, synchronous publication
         (lowest latency), heartbeats every 50 ms so that a lost fragment is
         repaired quickly, data-sharing OFF (explicit: the bounded types
         would switch it on; the SHM transport carries the data instead). -->
    <data_writer profile_name="navsafe.observation.writer">
      <topic>
        <historyQos><kind>KEEP_LAST</kind><depth>8</depth></historyQos>
        <resourceLimitsQos>
          <max_samples>8192</max_samples>
          <max_instances>1024</max_instances>
          <max_samples_per_instance>8</max_samples_per_instance>
          <allocated_samples>32</allocated_samples>
        </resourceLimitsQos>
      </topic>
      <qos>
        <reliability>
          <kind>RELIABLE</kind>
          <max_blocking_time><sec>1</sec><nanosec>0</nanosec></max_blocking_time>
        </reliability>
        <durability><kind>VOLATILE</kind></durability>
        <publishMode><kind>SYNCHRONOUS</kind></publishMode>
        <data_sharing><kind>OFF</kind></data_sharing>
      </qos>
      <times>
        <heartbeatPeriod><sec>0</sec><nanosec>50000000</nanosec></heartbeatPeriod>
      </times>
      <historyMemoryPolicy>PREALLOCATED_WITH_REALLOC</historyMemoryPolicy>
    </data_writer>
    <data_reader profile_name="navsafe.observation.reader">
      <topic>
        <historyQos><kind>KEEP_LAST</kind><depth>8</depth></historyQos>
        <resourceLimitsQos>
          <max_samples>8192</max_samples>
          <max_instances>1024</max_instances>
          <max_samples_per_instance>8</max_samples_per_instance>
          <allocated_samples>32</allocated_samples>
        </resourceLimitsQos>
      </topic>
      <qos>
        <reliability><kind>RELIABLE</kind></reliability>
        <durability><kind>VOLATILE</kind></durability>
        <data_sharing><kind>OFF</kind></data_sharing>
      </qos>
      <historyMemoryPolicy>PREALLOCATED_WITH_REALLOC</historyMemoryPolicy>
    </data_reader>

    <data_writer profile_name="navsafe.action.writer">
      <topic>
        <historyQos><kind>KEEP_LAST</kind><depth>8</depth></historyQos>
        <resourceLimitsQos>
          <max_samples>8192</max_samples>
          <max_instances>1024</max_instances>
          <max_samples_per_instance>8</max_samples_per_instance>
          <allocated_samples>32</allocated_samples>
        </resourceLimitsQos>
      </topic>
      <qos>
        <reliability>
          <kind>RELIABLE</kind>
          <max_blocking_time><sec>1</sec><nanosec>0</nanosec></max_blocking_time>
        </reliability>
        <durability><kind>VOLATILE</kind></durability>
        <publishMode><kind>SYNCHRONOUS</kind></publishMode>
        <data_sharing><kind>OFF</kind></data_sharing>
      </qos>
      <times>
        <heartbeatPeriod><sec>0</sec><nanosec>50000000</nanosec></heartbeatPeriod>
      </times>
      <historyMemoryPolicy>PREALLOCATED_WITH_REALLOC</historyMemoryPolicy>
    </data_writer>
    <!-- The server's action reader: KEEP_ALL, not KEEP_LAST. Every writer of
         the domain shares the instance (server id, env id), so with KEEP_LAST
         a flood of foreign samples pushed the owner's action out of the
         history before the listener took it, and a lockstep client waited
         for good. With KEEP_ALL a full instance refuses a new sample
         instead, and RELIABLE delivery repeats it once the listener has
         drained the instance (it takes every sample at once and drops the
         foreign ones by their sender): a flood slows the owner down, it
         cannot make it lose an action. -->
    <data_reader profile_name="navsafe.action.reader">
      <topic>
        <historyQos><kind>KEEP_ALL</kind></historyQos>
        <resourceLimitsQos>
          <max_samples>65536</max_samples>
          <max_instances>1024</max_instances>
          <max_samples_per_instance>64</max_samples_per_instance>
          <allocated_samples>32</allocated_samples>
        </resourceLimitsQos>
      </topic>
      <qos>
        <reliability><kind>RELIABLE</kind></reliability>
        <durability><kind>VOLATILE</kind></durability>
        <data_sharing><kind>OFF</kind></data_sharing>
      </qos>
      <historyMemoryPolicy>PREALLOCATED_WITH_REALLOC</historyMemoryPolicy>
    </data_reader>

    <!-- Batched observation / action: one instance per server; a batch can
         be large (16 envs x 643 floats = 41 KB), so the history allocates
         what a sample needs (DYNAMIC_REUSABLE) instead of the type's bound. -->
    <data_writer profile_name="navsafe.batch.writer">
      <topic>
        <historyQos><kind>KEEP_LAST</kind><depth>4</depth></historyQos>
        <resourceLimitsQos>
          <max_samples>256</max_samples>
          <max_instances>64</max_instances>
          <max_samples_per_instance>4</max_samples_per_instance>
          <allocated_samples>4</allocated_samples>
        </resourceLimitsQos>
      </topic>
      <qos>
        <reliability>
          <kind>RELIABLE</kind>
          <max_blocking_time><sec>1</sec><nanosec>0</nanosec></max_blocking_time>
        </reliability>
        <durability><kind>VOLATILE</kind></durability>
        <publishMode><kind>SYNCHRONOUS</kind></publishMode>
        <data_sharing><kind>OFF</kind></data_sharing>
      </qos>
      <times>
        <heartbeatPeriod><sec>0</sec><nanosec>50000000</nanosec></heartbeatPeriod>
      </times>
      <historyMemoryPolicy>DYNAMIC_REUSABLE</historyMemoryPolicy>
    </data_writer>
    <data_reader profile_name="navsafe.batch.reader">
      <topic>
        <historyQos><kind>KEEP_LAST</kind><depth>4</depth></historyQos>
        <resourceLimitsQos>
          <max_samples>256</max_samples>
          <max_instances>64</max_instances>
          <max_samples_per_instance>4</max_samples_per_instance>
          <allocated_samples>4</allocated_samples>
        </resourceLimitsQos>
      </topic>
      <qos>
        <reliability><kind>RELIABLE</kind></reliability>
        <durability><kind>VOLATILE</kind></durability>
        <data_sharing><kind>OFF</kind></data_sharing>
      </qos>
      <historyMemoryPolicy>DYNAMIC_REUSABLE</historyMemoryPolicy>
    </data_reader>

    <!-- The server's action-batch reader: KEEP_ALL for the reason given at
         navsafe.action.reader (one instance per server, shared by every
         writer). -->
    <data_reader profile_name="navsafe.action_batch.reader">
      <topic>
        <historyQos><kind>KEEP_ALL</kind></historyQos>
        <resourceLimitsQos>
          <max_samples>2048</max_samples>
          <max_instances>64</max_instances>
          <max_samples_per_instance>32</max_samples_per_instance>
          <allocated_samples>4</allocated_samples>
        </resourceLimitsQos>
      </topic>
      <qos>
        <reliability><kind>RELIABLE</kind></reliability>
        <durability><kind>VOLATILE</kind></durability>
        <data_sharing><kind>OFF</kind></data_sharing>
      </qos>
      <historyMemoryPolicy>DYNAMIC_REUSABLE</historyMemoryPolicy>
    </data_reader>

    <!-- ======================= other topics ============================= -->
    <!-- World state: ground truth for viewers; BEST_EFFORT, KEEP_LAST 1 per
         env (only the newest matters). -->
    <data_writer profile_name="navsafe.world_state.writer">
      <topic>
        <historyQos><kind>KEEP_LAST</kind><depth>1</depth></historyQos>
        <resourceLimitsQos>
          <max_samples>1024</max_samples>
          <max_instances>1024</max_instances>
          <max_samples_per_instance>1</max_samples_per_instance>
          <allocated_samples>16</allocated_samples>
        </resourceLimitsQos>
      </topic>
      <qos>
        <reliability><kind>BEST_EFFORT</kind></reliability>
        <durability><kind>VOLATILE</kind></durability>
        <data_sharing><kind>OFF</kind></data_sharing>
      </qos>
      <historyMemoryPolicy>PREALLOCATED_WITH_REALLOC</historyMemoryPolicy>
    </data_writer>
    <data_reader profile_name="navsafe.world_state.reader">
      <topic>
        <historyQos><kind>KEEP_LAST</kind><depth>1</depth></historyQos>
        <resourceLimitsQos>
          <max_samples>1024</max_samples>
          <max_instances>1024</max_instances>
          <max_samples_per_instance>1</max_samples_per_instance>
          <allocated_samples>16</allocated_samples>
        </resourceLimitsQos>
      </topic>
      <qos>
        <reliability><kind>BEST_EFFORT</kind></reliability>
        <durability><kind>VOLATILE</kind></durability>
        <data_sharing><kind>OFF</kind></data_sharing>
      </qos>
      <historyMemoryPolicy>PREALLOCATED_WITH_REALLOC</historyMemoryPolicy>
    </data_reader>

    <!-- World-state batch: every world state of one server round in one
         sample (the evaluator's stream). RELIABLE (a lost sample would make
         its episodes incomplete; RELIABLE also takes the shared-memory
         transport on one host), KEEP_LAST 64 batches (a writer never blocks
         on a slow reader: the oldest unacknowledged batch is dropped and the
         reader counts the gap), one instance per server, sized per sample
         (DYNAMIC_REUSABLE) like the observation batch. -->
    <data_writer profile_name="navsafe.world_state_batch.writer">
      <topic>
        <historyQos><kind>KEEP_LAST</kind><depth>64</depth></historyQos>
        <resourceLimitsQos>
          <max_samples>4096</max_samples>
          <max_instances>64</max_instances>
          <max_samples_per_instance>64</max_samples_per_instance>
          <allocated_samples>4</allocated_samples>
        </resourceLimitsQos>
      </topic>
      <qos>
        <reliability>
          <kind>RELIABLE</kind>
          <max_blocking_time><sec>0</sec><nanosec>100000000</nanosec></max_blocking_time>
        </reliability>
        <durability><kind>VOLATILE</kind></durability>
        <publishMode><kind>SYNCHRONOUS</kind></publishMode>
        <data_sharing><kind>OFF</kind></data_sharing>
      </qos>
      <times>
        <heartbeatPeriod><sec>0</sec><nanosec>100000000</nanosec></heartbeatPeriod>
      </times>
      <historyMemoryPolicy>DYNAMIC_REUSABLE</historyMemoryPolicy>
    </data_writer>
    <data_reader profile_name="navsafe.world_state_batch.reader">
      <topic>
        <historyQos><kind>KEEP_LAST</kind><depth>64</depth></historyQos>
        <resourceLimitsQos>
          <max_samples>4096</max_samples>
          <max_instances>64</max_instances>
          <max_samples_per_instance>64</max_samples_per_instance>
          <allocated_samples>4</allocated_samples>
        </resourceLimitsQos>
      </topic>
      <qos>
        <reliability><kind>RELIABLE</kind></reliability>
        <durability><kind>VOLATILE</kind></durability>
        <data_sharing><kind>OFF</kind></data_sharing>
      </qos>
      <historyMemoryPolicy>DYNAMIC_REUSABLE</historyMemoryPolicy>
    </data_reader>

    <!-- Episode events: RELIABLE, KEEP_LAST 32 per env, TRANSIENT_LOCAL (a
         late evaluator sees the last events of every env). -->
    <data_writer profile_name="navsafe.episode_event.writer">
      <topic>
        <historyQos><kind>KEEP_LAST</kind><depth>32</depth></historyQos>
        <resourceLimitsQos>
          <max_samples>32768</max_samples>
          <max_instances>1024</max_instances>
          <max_samples_per_instance>32</max_samples_per_instance>
          <allocated_samples>64</allocated_samples>
        </resourceLimitsQos>
      </topic>
      <qos>
        <reliability>
          <kind>RELIABLE</kind>
          <max_blocking_time><sec>1</sec><nanosec>0</nanosec></max_blocking_time>
        </reliability>
        <durability><kind>TRANSIENT_LOCAL</kind></durability>
        <data_sharing><kind>OFF</kind></data_sharing>
      </qos>
      <historyMemoryPolicy>PREALLOCATED_WITH_REALLOC</historyMemoryPolicy>
    </data_writer>
    <data_reader profile_name="navsafe.episode_event.reader">
      <topic>
        <historyQos><kind>KEEP_LAST</kind><depth>32</depth></historyQos>
        <resourceLimitsQos>
          <max_samples>32768</max_samples>
          <max_instances>1024</max_instances>
          <max_samples_per_instance>32</max_samples_per_instance>
          <allocated_samples>64</allocated_samples>
        </resourceLimitsQos>
      </topic>
      <qos>
        <reliability><kind>RELIABLE</kind></reliability>
        <durability><kind>TRANSIENT_LOCAL</kind></durability>
        <data_sharing><kind>OFF</kind></data_sharing>
      </qos>
      <historyMemoryPolicy>PREALLOCATED_WITH_REALLOC</historyMemoryPolicy>
    </data_reader>

    <!-- Control: RELIABLE, KEEP_LAST 64, VOLATILE (a command is meant for
         the server that is there now); one instance per server. -->
    <data_writer profile_name="navsafe.control.writer">
      <topic>
        <historyQos><kind>KEEP_LAST</kind><depth>64</depth></historyQos>
        <resourceLimitsQos>
          <max_samples>16384</max_samples>
          <max_instances>256</max_instances>
          <max_samples_per_instance>64</max_samples_per_instance>
          <allocated_samples>16</allocated_samples>
        </resourceLimitsQos>
      </topic>
      <qos>
        <reliability>
          <kind>RELIABLE</kind>
          <max_blocking_time><sec>1</sec><nanosec>0</nanosec></max_blocking_time>
        </reliability>
        <durability><kind>VOLATILE</kind></durability>
        <data_sharing><kind>OFF</kind></data_sharing>
      </qos>
      <times>
        <heartbeatPeriod><sec>0</sec><nanosec>50000000</nanosec></heartbeatPeriod>
      </times>
      <historyMemoryPolicy>PREALLOCATED_WITH_REALLOC</historyMemoryPolicy>
    </data_writer>
    <data_reader profile_name="navsafe.control.reader">
      <topic>
        <historyQos><kind>KEEP_LAST</kind><depth>64</depth></historyQos>
        <resourceLimitsQos>
          <max_samples>16384</max_samples>
          <max_instances>256</max_instances>
          <max_samples_per_instance>64</max_samples_per_instance>
          <allocated_samples>16</allocated_samples>
        </resourceLimitsQos>
      </topic>
      <qos>
        <reliability><kind>RELIABLE</kind></reliability>
        <durability><kind>VOLATILE</kind></durability>
        <data_sharing><kind>OFF</kind></data_sharing>
      </qos>
      <historyMemoryPolicy>PREALLOCATED_WITH_REALLOC</historyMemoryPolicy>
    </data_reader>

    <!-- Control replies: as control, but keyed by (server id, client id):
         up to 4096 instances, twice the largest reply_table_size, so that
         instances the server has unregistered but a reader has not
         acknowledged yet never make a new client's reply fail (the server
         unregisters the instance of a client that left, went quiet or fell
         out of its table). A client waits for one reply at a time: KEEP_LAST
         8 per instance. -->
    <data_writer profile_name="navsafe.control_reply.writer">
      <topic>
        <historyQos><kind>KEEP_LAST</kind><depth>8</depth></historyQos>
        <resourceLimitsQos>
          <max_samples>32768</max_samples>
          <max_instances>4096</max_instances>
          <max_samples_per_instance>8</max_samples_per_instance>
          <allocated_samples>16</allocated_samples>
        </resourceLimitsQos>
      </topic>
      <qos>
        <reliability>
          <kind>RELIABLE</kind>
          <max_blocking_time><sec>1</sec><nanosec>0</nanosec></max_blocking_time>
        </reliability>
        <durability><kind>VOLATILE</kind></durability>
        <data_sharing><kind>OFF</kind></data_sharing>
      </qos>
      <times>
        <heartbeatPeriod><sec>0</sec><nanosec>50000000</nanosec></heartbeatPeriod>
      </times>
      <historyMemoryPolicy>PREALLOCATED_WITH_REALLOC</historyMemoryPolicy>
    </data_writer>
    <data_reader profile_name="navsafe.control_reply.reader">
      <topic>
        <historyQos><kind>KEEP_LAST</kind><depth>8</depth></historyQos>
        <resourceLimitsQos>
          <max_samples>32768</max_samples>
          <max_instances>4096</max_instances>
          <max_samples_per_instance>8</max_samples_per_instance>
          <allocated_samples>16</allocated_samples>
        </resourceLimitsQos>
      </topic>
      <qos>
        <reliability><kind>RELIABLE</kind></reliability>
        <durability><kind>VOLATILE</kind></durability>
        <data_sharing><kind>OFF</kind></data_sharing>
      </qos>
      <historyMemoryPolicy>PREALLOCATED_WITH_REALLOC</historyMemoryPolicy>
    </data_reader>

    <!-- Server status: heartbeat, RELIABLE, TRANSIENT_LOCAL, KEEP_LAST 1 per
         server, so a client that joins late sees every live server at once. -->
    <data_writer profile_name="navsafe.status.writer">
      <topic>
        <historyQos><kind>KEEP_LAST</kind><depth>1</depth></historyQos>
        <resourceLimitsQos>
          <max_samples>16</max_samples>
          <max_instances>16</max_instances>
          <max_samples_per_instance>1</max_samples_per_instance>
          <allocated_samples>1</allocated_samples>
        </resourceLimitsQos>
      </topic>
      <qos>
        <reliability>
          <kind>RELIABLE</kind>
          <max_blocking_time><sec>1</sec><nanosec>0</nanosec></max_blocking_time>
        </reliability>
        <durability><kind>TRANSIENT_LOCAL</kind></durability>
        <data_sharing><kind>OFF</kind></data_sharing>
      </qos>
      <historyMemoryPolicy>PREALLOCATED_WITH_REALLOC</historyMemoryPolicy>
    </data_writer>
    <data_reader profile_name="navsafe.status.reader">
      <topic>
        <historyQos><kind>KEEP_LAST</kind><depth>1</depth></historyQos>
        <resourceLimitsQos>
          <max_samples>1024</max_samples>
          <max_instances>1024</max_instances>
          <max_samples_per_instance>1</max_samples_per_instance>
          <allocated_samples>16</allocated_samples>
        </resourceLimitsQos>
      </topic>
      <qos>
        <reliability><kind>RELIABLE</kind></reliability>
        <durability><kind>TRANSIENT_LOCAL</kind></durability>
        <data_sharing><kind>OFF</kind></data_sharing>
      </qos>
      <historyMemoryPolicy>PREALLOCATED_WITH_REALLOC</historyMemoryPolicy>
    </data_reader>

    <!-- ROS 2 topics of navsafe-ros2-bridge (docs/ros2.md): ROS 2's own
         default profiles (rmw's qos_profiles.h, tf2_ros's qos.hpp), so that
         ROS 2 nodes with their defaults match. No partition (ROS 2 uses
         none); unkeyed, unbounded types: dynamic payloads. -->
    <!-- rmw_qos_profile_sensor_data: scans -->
    <data_writer profile_name="ros2.sensor_data.writer">
      <topic>
        <historyQos><kind>KEEP_LAST</kind><depth>5</depth></historyQos>
      </topic>
      <qos>
        <reliability><kind>BEST_EFFORT</kind></reliability>
        <durability><kind>VOLATILE</kind></durability>
        <data_sharing><kind>OFF</kind></data_sharing>
      </qos>
      <historyMemoryPolicy>DYNAMIC_REUSABLE</historyMemoryPolicy>
    </data_writer>
    <!-- rmw_qos_profile_default: odometry, markers -->
    <data_writer profile_name="ros2.default.writer">
      <topic>
        <historyQos><kind>KEEP_LAST</kind><depth>10</depth></historyQos>
      </topic>
      <qos>
        <reliability><kind>RELIABLE</kind></reliability>
        <durability><kind>VOLATILE</kind></durability>
        <data_sharing><kind>OFF</kind></data_sharing>
      </qos>
      <historyMemoryPolicy>DYNAMIC_REUSABLE</historyMemoryPolicy>
    </data_writer>
    <!-- tf2_ros DynamicBroadcasterQoS: /tf -->
    <data_writer profile_name="ros2.tf.writer">
      <topic>
        <historyQos><kind>KEEP_LAST</kind><depth>100</depth></historyQos>
      </topic>
      <qos>
        <reliability><kind>RELIABLE</kind></reliability>
        <durability><kind>VOLATILE</kind></durability>
        <data_sharing><kind>OFF</kind></data_sharing>
      </qos>
      <historyMemoryPolicy>DYNAMIC_REUSABLE</historyMemoryPolicy>
    </data_writer>
    <!-- rclcpp ClockQoS (sensor data, depth 1): /clock -->
    <data_writer profile_name="ros2.clock.writer">
      <topic>
        <historyQos><kind>KEEP_LAST</kind><depth>1</depth></historyQos>
      </topic>
      <qos>
        <reliability><kind>BEST_EFFORT</kind></reliability>
        <durability><kind>VOLATILE</kind></durability>
        <data_sharing><kind>OFF</kind></data_sharing>
      </qos>
      <historyMemoryPolicy>DYNAMIC_REUSABLE</historyMemoryPolicy>
    </data_writer>
    <!-- rmw_qos_profile_default: cmd_vel (a BEST_EFFORT cmd_vel writer does not match) -->
    <data_reader profile_name="ros2.default.reader">
      <topic>
        <historyQos><kind>KEEP_LAST</kind><depth>10</depth></historyQos>
      </topic>
      <qos>
        <reliability><kind>RELIABLE</kind></reliability>
        <durability><kind>VOLATILE</kind></durability>
        <data_sharing><kind>OFF</kind></data_sharing>
      </qos>
      <historyMemoryPolicy>DYNAMIC_REUSABLE</historyMemoryPolicy>
    </data_reader>
    <!-- rmw_qos_profile_sensor_data: tests and tools that read the scans -->
    <data_reader profile_name="ros2.sensor_data.reader">
      <topic>
        <historyQos><kind>KEEP_LAST</kind><depth>5</depth></historyQos>
      </topic>
      <qos>
        <reliability><kind>BEST_EFFORT</kind></reliability>
        <durability><kind>VOLATILE</kind></durability>
        <data_sharing><kind>OFF</kind></data_sharing>
      </qos>
      <historyMemoryPolicy>DYNAMIC_REUSABLE</historyMemoryPolicy>
    </data_reader>
  </profiles>
</dds>
