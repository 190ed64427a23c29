# /etc/scanimate/track.yaml: the tracker daemon (docs/track.md). Unknown keys
# are errors; so are repeated keys.
name: tracker
# The acquire daemons' `sil` publishers (one entry per capture host).
subscribe:
  - tcp://10.0.1.1:5550
# Non-loopback endpoints need CURVE keys (security.mode: none opts out).
# An endpoint is tcp://IP:PORT (IP, [IPv6] or *; PORT 1..65535).
publish: tcp://0.0.0.0:5560
control: tcp://0.0.0.0:5561
security:
  mode: auto
  secret_key: /etc/scanimate/keys/tracker.key_secret
  # The clients allowed on publish and control (retarget daemon, viewers).
  authorised_keys: /etc/scanimate/keys/clients
  # The acquire daemons' public key, for the subscriptions.
  server_key: /etc/scanimate/keys/acquire.key
# The rig's calibration (cameras in rig order, as the acquire daemons'
# rig_index numbers them).
calibration: /etc/scanimate/calibration.yaml
# The performer's shape.json from `scanimate track SESSION` (a calibration
# take of this performer); without it the shape is fitted from the first
# shape_frames frame sets.
# shape: /var/lib/scanimate/performer/shape.json
shape_frames: 25
send_vertices: true
sync:
  mode: host_timestamps   # device_timestamps with PTP or a hardware trigger
  fps: 25
  tolerance_fraction: 0.25
  deadline_periods: 2
tracker:
  max_iterations: 30
  frame_budget_ms: 40     # one period: a later frame is reported late
  lost_iou: 0.5
  threads: 1
watchdog_interval_s: 5
# The tracker's recent poses, for a restart to go on from instead of a
# global search (docs/track.md "Resuming"; the unit's StateDirectory).
state_file: /var/lib/scanimate/track-state
