# Life-cycle of a run, published by the run's source (the plant or the rig bridge) with
# reliable, transient-local QoS so late joiners see the latest state.

uint8 STARTING=0
uint8 RUNNING=1
uint8 FINISHED=2              # the scenario ended normally; last_sample_index is final
uint8 ABORTED=3               # stopped early (SIGINT, fault); last_sample_index is the last sent

std_msgs/Header header
string source_node            # fully qualified name of the publishing node
string scenario               # scenario / run name
uint8 state
uint64 last_sample_index      # index of the last sample published so far
float64 sim_time              # simulated time of that sample (s)
