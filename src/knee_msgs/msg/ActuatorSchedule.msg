# An activity's whole setpoint schedule in one message (the experiment node
# sends it once, at goal start, on /kks/setpoint_schedule). Each change means
# what it means on /kks/setpoint: its header.stamp is the simulation time the
# change starts at, and the channel ramps to value over ramp_time_s. One
# message, because a schedule can hold thousands of changes (a 10 s gait
# cycle: about 3100) and a stream of single changes that long overruns any
# bounded history.

std_msgs/Header header            # stamp: simulation time of sending; frame_id: ""
ActuatorSetpoint[] changes        # in order of start time per channel
