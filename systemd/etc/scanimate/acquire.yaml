# /etc/scanimate/acquire.yaml: the acquire daemon of this capture host
# (docs/acquire.md). Unknown keys are errors.
host: capture-1
# Non-loopback endpoints need CURVE keys (security.mode: none opts out).
publish: tcp://0.0.0.0:5550
control: tcp://0.0.0.0:5551
security:
  mode: auto
  secret_key: /etc/scanimate/keys/acquire-capture-1.key_secret
  authorised_keys: /etc/scanimate/keys/clients
silhouette:
  method: chromaticity
  mask_encoding: rle
preview:
  max_side: 320
  quality: 75
watchdog_interval_s: 5
cameras:
  - name: cam0
    uri: aravis://Aravis-Fake-TEST1
    rig_index: 0
    background: /var/lib/scanimate/background/cam0.png
    exposure_us: 8000
    frame_rate: 25
    pixel_format: BayerRG8
    trigger: hardware
    trigger_line: Line1
    ptp: true
