# Recorder parameters (python -m traction_monitor.recorder_node --ros-args --params-file <this file>).
# Keyed /** so that it applies under any namespace; read-only. Written by tools/param_files.py.
/**:
  ros__parameters:
    # the MCAP file to write (refused if it exists; '' = bags/record-<UTC>.mcap)
    output: ''
    # topics to record (fully qualified; [''] = every topic of the graph)
    topics: ['']
    # topics never recorded
    exclude: [/rosout, /parameter_events]
    # log_time: 'header' (the message's stamp, if it has one) or 'receive'
    time_source: header
    # how often the graph is searched for new topics, s
    discovery_period_s: 0.1
    # MCAP chunk size, bytes
    chunk_size: 262144
    # the reader's queue depth per topic (keep all)
    depth: 10000
    # a YAML file of what produced the run (traction run writes it): written into the bag as its 'traction' metadata record and attachments ('' = none)
    provenance_file: ''
