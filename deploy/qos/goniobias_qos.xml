<?xml version="1.0" encoding="UTF-8" ?>
<!--
  Fast DDS 2.9 QoS profiles of goniobias, selected by name (dds.participant_profile in the JSON
  config, or serve/simulate/monitor flag dash-dash-profile). The code starts every endpoint from
  the named data_writer / data_reader profile here and then sets history depth and resource
  limits from the configured channel count (docs/fastdds.md §2: the default allows 10 instances).

  Participant profiles (transport):
    goniobias_udp_loopback  UDPv4 on 127.0.0.1 only, 4 MiB socket buffers (tests, demo)
    goniobias_udp           UDPv4 on every interface, 4 MiB socket buffers (a real network)
    goniobias_shm           shared memory only, 16 MiB segment (same host, fastest)
    goniobias_default       Fast DDS builtin transports (UDPv4 + SHM)
-->
<dds xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <profiles>
    <transport_descriptors>
      <transport_descriptor>
        <transport_id>goniobias_udp_lo</transport_id>
        <type>UDPv4</type>
        <sendBufferSize>4194304</sendBufferSize>
        <receiveBufferSize>4194304</receiveBufferSize>
        <interfaceWhiteList>
          <address>127.0.0.1</address>
        </interfaceWhiteList>
      </transport_descriptor>
      <transport_descriptor>
        <transport_id>goniobias_udp_any</transport_id>
        <type>UDPv4</type>
        <sendBufferSize>4194304</sendBufferSize>
        <receiveBufferSize>4194304</receiveBufferSize>
      </transport_descriptor>
      <transport_descriptor>
        <transport_id>goniobias_shm</transport_id>
        <type>SHM</type>
        <segment_size>16777216</segment_size>
        <port_queue_capacity>8192</port_queue_capacity>
        <healthy_check_timeout_ms>250</healthy_check_timeout_ms>
      </transport_descriptor>
    </transport_descriptors>

    <participant profile_name="goniobias_udp_loopback">
      <rtps>
        <userTransports>
          <transport_id>goniobias_udp_lo</transport_id>
        </userTransports>
        <useBuiltinTransports>false</useBuiltinTransports>
      </rtps>
    </participant>

    <participant profile_name="goniobias_udp">
      <rtps>
        <userTransports>
          <transport_id>goniobias_udp_any</transport_id>
        </userTransports>
        <useBuiltinTransports>false</useBuiltinTransports>
      </rtps>
    </participant>

    <participant profile_name="goniobias_shm">
      <rtps>
        <builtin>
          <discovery_config>
            <leaseAnnouncement>
              <sec>0</sec>
              <nanosec>250000000</nanosec>
            </leaseAnnouncement>
          </discovery_config>
        </builtin>
        <userTransports>
          <transport_id>goniobias_shm</transport_id>
        </userTransports>
        <useBuiltinTransports>false</useBuiltinTransports>
      </rtps>
    </participant>

    <participant profile_name="goniobias_default">
      <rtps/>
    </participant>

    <!-- Input: BEST_EFFORT so sensors may publish best effort (a reliable writer also matches).
         Depth and limits are set in code from pool.max_channels and dds.sample_history_depth. -->
    <data_reader profile_name="goniobias_samples_reader">
      <qos>
        <reliability><kind>BEST_EFFORT</kind></reliability>
        <durability><kind>VOLATILE</kind></durability>
      </qos>
    </data_reader>

    <data_writer profile_name="goniobias_samples_writer">
      <qos>
        <reliability><kind>BEST_EFFORT</kind></reliability>
        <durability><kind>VOLATILE</kind></durability>
      </qos>
    </data_writer>

    <!-- Input that survives a service restart (dds.refill_history_depth > 0): the reader asks for
         RELIABLE + TRANSIENT_LOCAL, so a publisher that keeps its last N samples per channel
         delivers them to the restarted service and the outage gap is refilled. Only such
         publishers match this reader (a BEST_EFFORT or VOLATILE writer offers less: it is logged as
         an incompatible QoS). History KEEP_ALL is set in code: a full reader history then makes
         the writer resend instead of losing samples. -->
    <data_reader profile_name="goniobias_samples_reader_refill">
      <qos>
        <reliability><kind>RELIABLE</kind></reliability>
        <durability><kind>TRANSIENT_LOCAL</kind></durability>
      </qos>
    </data_reader>

    <!-- A publisher that keeps history for the refill (the simulator's writer-history option).
         Heartbeat 50 ms: the 3 s default stalls reliable delivery (docs/fastdds.md). -->
    <data_writer profile_name="goniobias_samples_writer_history">
      <qos>
        <reliability><kind>RELIABLE</kind></reliability>
        <durability><kind>TRANSIENT_LOCAL</kind></durability>
      </qos>
      <times>
        <heartbeatPeriod><sec>0</sec><nanosec>50000000</nanosec></heartbeatPeriod>
      </times>
    </data_writer>

    <!-- Estimates: RELIABLE + TRANSIENT_LOCAL, KEEP_LAST 1 per channel (set in code), heartbeat
         50 ms (the 3 s default stalls reliable delivery: docs/fastdds.md §5). A late-joining reader
         gets the latest estimate of every channel.
         Ownership SHARED (every vendor's default), so a consumer with default QoS plus RELIABLE
         and TRANSIENT_LOCAL matches. A standby pair turns EXCLUSIVE on (ownership.exclusive,
         serve dash-dash-exclusive-ownership): both replicas of a shard publish the same channels
         and readers take each channel from the strongest writer whose AUTOMATIC liveliness lease
         (1 s) has not run out; its consumers must then read EXCLUSIVE (a SHARED reader does not
         match an EXCLUSIVE writer, nor the reverse): goniobias_estimates_reader_exclusive.
         goniobias serve sets kind, strength and lease from its config (ownership.*); the values
         here serve other consumers and tools that load this file. -->
    <data_writer profile_name="goniobias_estimates_writer">
      <qos>
        <reliability>
          <kind>RELIABLE</kind>
          <max_blocking_time><sec>0</sec><nanosec>100000000</nanosec></max_blocking_time>
        </reliability>
        <durability><kind>TRANSIENT_LOCAL</kind></durability>
        <ownership><kind>SHARED</kind></ownership>
        <ownershipStrength><value>0</value></ownershipStrength>
        <liveliness>
          <kind>AUTOMATIC</kind>
          <lease_duration><sec>1</sec><nanosec>0</nanosec></lease_duration>
          <announcement_period><sec>0</sec><nanosec>333000000</nanosec></announcement_period>
        </liveliness>
      </qos>
      <times>
        <heartbeatPeriod><sec>0</sec><nanosec>50000000</nanosec></heartbeatPeriod>
      </times>
    </data_writer>

    <!-- SensorBiasEstimates (KEEP_LAST 16 per sensor) and PassBiasEstimates (KEEP_LAST 8 per
         channel), set in code: every sample is a state a consumer must see, so a sensor's burst
         (one estimate per channel at the drain) stays in the history until acknowledged instead
         of overwriting an unrepaired one (docs/fastdds.md §5); a late joiner gets the latest of
         each, last. -->
    <data_writer profile_name="goniobias_sensors_writer">
      <qos>
        <reliability>
          <kind>RELIABLE</kind>
          <max_blocking_time><sec>0</sec><nanosec>100000000</nanosec></max_blocking_time>
        </reliability>
        <durability><kind>TRANSIENT_LOCAL</kind></durability>
        <ownership><kind>SHARED</kind></ownership>
        <ownershipStrength><value>0</value></ownershipStrength>
        <liveliness>
          <kind>AUTOMATIC</kind>
          <lease_duration><sec>1</sec><nanosec>0</nanosec></lease_duration>
          <announcement_period><sec>0</sec><nanosec>333000000</nanosec></announcement_period>
        </liveliness>
      </qos>
      <times>
        <heartbeatPeriod><sec>0</sec><nanosec>50000000</nanosec></heartbeatPeriod>
      </times>
    </data_writer>

    <data_writer profile_name="goniobias_passes_writer">
      <qos>
        <reliability>
          <kind>RELIABLE</kind>
          <max_blocking_time><sec>0</sec><nanosec>100000000</nanosec></max_blocking_time>
        </reliability>
        <durability><kind>TRANSIENT_LOCAL</kind></durability>
        <ownership><kind>SHARED</kind></ownership>
        <ownershipStrength><value>0</value></ownershipStrength>
        <liveliness>
          <kind>AUTOMATIC</kind>
          <lease_duration><sec>1</sec><nanosec>0</nanosec></lease_duration>
          <announcement_period><sec>0</sec><nanosec>333000000</nanosec></announcement_period>
        </liveliness>
      </qos>
      <times>
        <heartbeatPeriod><sec>0</sec><nanosec>50000000</nanosec></heartbeatPeriod>
      </times>
    </data_writer>

    <!-- CorrectedAngleSamples (compensation.enabled): a stream like the input, one message per
         channel per worker round. BEST_EFFORT so that a slow consumer never holds the workers
         (RELIABLE under a sample stream collapses: docs/fastdds.md §5); a consumer must read
         BEST_EFFORT too (a RELIABLE reader does not match a BEST_EFFORT writer). Depth and
         limits are set in code. -->
    <data_writer profile_name="goniobias_corrected_writer">
      <qos>
        <reliability><kind>BEST_EFFORT</kind></reliability>
        <durability><kind>VOLATILE</kind></durability>
      </qos>
    </data_writer>

    <data_reader profile_name="goniobias_corrected_reader">
      <qos>
        <reliability><kind>BEST_EFFORT</kind></reliability>
        <durability><kind>VOLATILE</kind></durability>
      </qos>
    </data_reader>

    <data_writer profile_name="goniobias_status_writer">
      <qos>
        <reliability>
          <kind>RELIABLE</kind>
          <max_blocking_time><sec>0</sec><nanosec>100000000</nanosec></max_blocking_time>
        </reliability>
        <durability><kind>TRANSIENT_LOCAL</kind></durability>
        <ownership><kind>SHARED</kind></ownership>
        <ownershipStrength><value>0</value></ownershipStrength>
        <liveliness>
          <kind>AUTOMATIC</kind>
          <lease_duration><sec>1</sec><nanosec>0</nanosec></lease_duration>
          <announcement_period><sec>0</sec><nanosec>333000000</nanosec></announcement_period>
        </liveliness>
      </qos>
      <times>
        <heartbeatPeriod><sec>0</sec><nanosec>50000000</nanosec></heartbeatPeriod>
      </times>
    </data_writer>

    <data_reader profile_name="goniobias_estimates_reader">
      <qos>
        <reliability><kind>RELIABLE</kind></reliability>
        <durability><kind>TRANSIENT_LOCAL</kind></durability>
        <ownership><kind>SHARED</kind></ownership>
      </qos>
    </data_reader>

    <!-- For the consumers of a standby pair (ownership.exclusive = true). -->
    <data_reader profile_name="goniobias_estimates_reader_exclusive">
      <qos>
        <reliability><kind>RELIABLE</kind></reliability>
        <durability><kind>TRANSIENT_LOCAL</kind></durability>
        <ownership><kind>EXCLUSIVE</kind></ownership>
      </qos>
    </data_reader>
  </profiles>
</dds>
