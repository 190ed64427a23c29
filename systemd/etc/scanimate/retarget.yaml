# /etc/scanimate/retarget.yaml: the retarget daemon (docs/retargetd.md).
# Unknown keys are errors; so are repeated keys.
name: retargetd
# The tracker's `pose` publishers.
subscribe:
  - tcp://10.0.1.10:5560
# Non-loopback endpoints need CURVE keys (security.mode: none opts out).
# An endpoint is tcp://IP:PORT (IP, [IPv6] or *; PORT 1..65535).
publish: tcp://0.0.0.0:5570
control: tcp://0.0.0.0:5571
security:
  mode: auto
  secret_key: /etc/scanimate/keys/retargetd.key_secret
  # The clients allowed on publish and control (recorders, viewers, status).
  authorised_keys: /etc/scanimate/keys/clients
  # The tracker's public key, for the subscriptions.
  server_key: /etc/scanimate/keys/tracker.key
# The template in its rest pose with the tracker's connectivity (a `scanimate
# track SESSION --out DIR` output's template_reference.obj of this
# performer), the scan to animate and their marker pairs (`scanimate scan`
# writes both for a generated scan; docs/correspondences.md).
template_reference: /var/lib/scanimate/performer/template_reference.obj
target: /var/lib/scanimate/scan/scan.ply
correspondences: /var/lib/scanimate/scan/correspondences.json
# scan_id: scan.ply     # in each scan message; default: the target's file name
retarget:
  method: fast          # fast or direct (docs/retarget.md)
  constraints: markers  # markers (scan follows the marked triangles) or none (the paper's)
  constraint_weight: 1
  threads: 0            # 0: all cores
  # What set-up computed for this scan (the unit's CacheDirectory): a
  # restart reads it instead of factorising again (docs/retarget.md).
  setup_cache: /var/cache/scanimate/retarget-setup.cache
# Recording the deformed frames (leave out for none): NNNNNN.ply per source
# frame and/or animation.pc2 with rest.obj, never half-written.
# record:
#   folder: /var/lib/scanimate/retargeted
#   ply: true
#   pc2: false
watchdog_interval_s: 5
