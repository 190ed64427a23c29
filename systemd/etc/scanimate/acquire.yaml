# /etc/scanimate/acquire.yaml: the acquire daemon of this capture host
# (docs/acquire.md). Unknown keys are errors; so are repeated keys.
host: capture-1
# Non-loopback endpoints need CURVE keys (security.mode: none opts out).
# An endpoint is tcp://IP:PORT (IP, [IPv6] or *; PORT 1..65535).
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
# One entry per camera of this host. Each needs a name (as in the rig's
# calibration), a uri (docs/cameras.md) and the empty studio's plate as this
# camera sees it (a PNG of the camera's frame size). Uncomment and edit the
# entry of your backend; the first entry is a GigE camera.
cameras:
  # GigE Vision / USB3 Vision camera (Aravis): its device id or IP address.
  # `arv-tool-0.8` lists them; aravis://Aravis-Fake-TEST1 is Aravis's fake
  # camera (arv-fake-gv-camera-0.8 -s TEST1), a GigE peer on loopback.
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
  # A V4L2 capture device (a USB webcam, a capture card).
  # - name: cam1
  #   uri: v4l2:///dev/video0
  #   rig_index: 1
  #   background: /var/lib/scanimate/background/cam1.png
  #   width: 1280
  #   height: 720
  #   frame_rate: 30
  # A libcamera camera (`cam -l` lists the ids).
  # - name: cam2
  #   uri: libcamera:///base/soc/i2c0mux/i2c@1/imx477@1a
  #   rig_index: 2
  #   background: /var/lib/scanimate/background/cam2.png
  # A recorded session replayed as if live, looping (a test rig, a demo).
  # - name: cam3
  #   uri: replay:///var/lib/scanimate/sessions/walk?camera=cam3&loop=1
  #   rig_index: 3
  #   background: /var/lib/scanimate/sessions/walk/background/cam3.png
  # Camera 4 of the simulated studio (no hardware at all; renders with Mesa).
  # - name: cam4
  #   uri: sim://?camera=4&width=320&height=240
  #   rig_index: 4
  #   background: /var/lib/scanimate/background/sim-cam4.png
