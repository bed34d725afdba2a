<?xml version="1.0" encoding="UTF-8"?>
<!--
  Fast DDS profiles for kneesim, loaded through FASTRTPS_DEFAULT_PROFILES_FILE
  (scripts/env.sh sets it unless you have set your own).

  Why: a service (and so every action's goal/result service) sends its reply
  only once the client's reply reader is matched; rmw_fastrtps waits for that
  match for the reply writer's reliability max_blocking_time, 100 ms by
  default, and then drops the reply (rmw_fastrtps PR 704). DDS discovery on
  this class of machine takes ~2.4 s one time in ten, so a goal sent right
  after server_is_ready() lost its response now and then and the client
  waited forever. 5 s covers the slow discovery; it only ever blocks while
  the reply reader is still unmatched.

  Participant lease 5 s (Fast DDS default 20 s), announced every second: a
  node that is killed leaves its readers matched until its lease runs out, and
  a reliable writer waiting for every reader's acknowledgement (the setpoint
  schedule) waits for the dead ones too. 5 s lets a restarted rig run again
  within seconds while a live but busy process may miss four announcements.
-->
<dds xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <profiles>
    <participant profile_name="kneesim_participant" is_default_profile="true">
      <rtps>
        <builtin>
          <discovery_config>
            <leaseDuration>
              <sec>5</sec>
            </leaseDuration>
            <leaseAnnouncement>
              <sec>1</sec>
            </leaseAnnouncement>
          </discovery_config>
        </builtin>
      </rtps>
    </participant>
    <publisher profile_name="service">
      <qos>
        <reliability>
          <max_blocking_time>
            <sec>5</sec>
          </max_blocking_time>
        </reliability>
      </qos>
    </publisher>
  </profiles>
</dds>
