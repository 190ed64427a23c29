# The benchmarks' command lines: CLI11 with the app's validators and exit
# codes (bench_cli.h).
add_library(bench_cli STATIC bench_cli.cc ${PROJECT_SOURCE_DIR}/app/cli_checks.cc)
target_include_directories(bench_cli PUBLIC ${CMAKE_CURRENT_SOURCE_DIR} ${PROJECT_SOURCE_DIR}/app)
target_link_libraries(bench_cli PUBLIC scanimate::core CLI11::CLI11 PRIVATE spdlog::spdlog)

# scripts/bench retarget: the direct method against the fast one on tubes and
# the studio's workload (scans, markers, clips, simulated ground truth; inputs
# cached, retarget_workload.h).
add_executable(bench_retarget retarget_bench.cc retarget_workload.cc retarget_picture.cc)
target_link_libraries(bench_retarget PRIVATE bench_cli scanimate::retarget scanimate::sim
  scanimate::tracking scanimate::core opencv_imgproc)
target_compile_definitions(bench_retarget PRIVATE SCANIMATE_SHARED_DATA="${SCANIMATE_SHARED_DATA}")

if(SCANIMATE_BUILD_TESTS)
  # Smoke test: the quick case runs and ends in its JSON line. Figures are
  # printed, never judged.
  add_test(NAME bench_retarget_quick COMMAND bench_retarget --quick)
  set_tests_properties(bench_retarget_quick PROPERTIES TIMEOUT 300
    PASS_REGULAR_EXPRESSION "\\{\"case\": \\[\"tube 20K\"\\], .*\"triangles\": \\[[0-9]+\\], .*\"fast_ms\": \\[[0-9.]+\\], .*\"volume_change_pct\": \\[null\\]\\}")
  # A bad group is bad input: exit 2, like the app (bench_cli.h).
  add_test(NAME bench_retarget_bad_group
    COMMAND sh -c "$<TARGET_FILE:bench_retarget> --groups nosuch; test $? -eq 2")
  set_tests_properties(bench_retarget_bad_group PROPERTIES TIMEOUT 60)
endif()

# scripts/bench correspond: suggested markers against true ones, by the
# retarget error on simulated ground truth (inputs shared with bench_retarget).
add_executable(bench_correspond correspond_bench.cc retarget_workload.cc)
target_link_libraries(bench_correspond PRIVATE bench_cli scanimate::correspond scanimate::retarget
  scanimate::sim scanimate::tracking scanimate::core)
target_compile_definitions(bench_correspond PRIVATE SCANIMATE_SHARED_DATA="${SCANIMATE_SHARED_DATA}")
if(SCANIMATE_BUILD_TESTS)
  # Smoke test: the generated walk, a few frames, ends in its JSON line.
  add_test(NAME bench_correspond_quick
    COMMAND bench_correspond --clips walk --frames 12 --posed-frame 6
            --cache ${CMAKE_BINARY_DIR}/bench_correspond_cache)
  set_tests_properties(bench_correspond_quick PROPERTIES TIMEOUT 600
    PASS_REGULAR_EXPRESSION "\\{\"cases\": \\[\"walk rest pose\", \"walk frame 6, 6 anchors\"\\], \"markers\": \\[[0-9]+, [0-9]+\\], .*\"ratio\": \\[[0-9.]+, [0-9.]+\\]")
endif()

add_executable(bench_render render_bench.cc)
target_link_libraries(bench_render PRIVATE bench_cli scanimate::sim scanimate::core)

if(SCANIMATE_BUILD_TESTS)
  # Smoke test: renders a few frame sets and ends in its JSON line; skipped
  # (exit code 77) where no EGL display can be created.
  add_test(NAME bench_render_quick COMMAND bench_render --quick)
  set_tests_properties(bench_render_quick PROPERTIES TIMEOUT 300 LABELS gl SKIP_RETURN_CODE 77
    PASS_REGULAR_EXPRESSION "\\{\"views\": [0-9]+, \"width\": [0-9]+, \"height\": [0-9]+, \"triangles\": [0-9]+, \"fps\": [0-9.]+\\}")
  # Without an EGL vendor (glvnd finds none) the renderer says why and the
  # benchmark reports "skipped".
  add_test(NAME bench_render_without_egl COMMAND bench_render --quick)
  set_tests_properties(bench_render_without_egl PROPERTIES TIMEOUT 60 LABELS gl
    ENVIRONMENT "__EGL_VENDOR_LIBRARY_FILENAMES=/nonexistent/egl_vendor.json"
    PASS_REGULAR_EXPRESSION "skipped: headless OpenGL unavailable: .*surfaceless")
endif()

# scripts/bench sim: the simulated studio (performer, walk, faults off, all
# views) at frame rate, side by side with skinning alone and session writing.
add_executable(bench_sim sim_bench.cc)
target_link_libraries(bench_sim PRIVATE bench_cli scanimate::sim scanimate::core)
if(SCANIMATE_BUILD_TESTS)
  add_test(NAME bench_sim_quick COMMAND bench_sim --quick)
  set_tests_properties(bench_sim_quick PROPERTIES TIMEOUT 300 LABELS gl
    PASS_REGULAR_EXPRESSION "\\{\"views\": [0-9]+, \"width\": [0-9]+, \"height\": [0-9]+, \"triangles\": [0-9]+, \"fps\": [0-9.]+\\}")
endif()

# scripts/bench sync: frame-set assembly of an hour of an 8-camera rig with
# free-running clocks, jitter and drops, scored against the simulator's frame
# numbers (no rendering).
add_executable(bench_sync sync_bench.cc)
target_link_libraries(bench_sync PRIVATE bench_cli scanimate::sync scanimate::sim scanimate::core)
if(SCANIMATE_BUILD_TESTS)
  add_test(NAME bench_sync_quick COMMAND bench_sync --quick)
  set_tests_properties(bench_sync_quick PROPERTIES TIMEOUT 300
    PASS_REGULAR_EXPRESSION "\\{\"sets\": [0-9]+, \"correct_pct\": [0-9.]+, \"wrong\": [0-9]+, \"incomplete_flagged\": [0-9]+\\}")
  # A bad count is bad input: exit 2, like the app (bench_cli.h).
  add_test(NAME bench_sync_bad_count
    COMMAND sh -c "$<TARGET_FILE:bench_sync> --frames -1; test $? -eq 2")
  set_tests_properties(bench_sync_bad_count PROPERTIES TIMEOUT 60)
endif()

# scripts/bench protocol: mask encodings (RLE vs PNG) and silhouette messages.
add_executable(bench_protocol protocol_bench.cc)
target_link_libraries(bench_protocol PRIVATE bench_cli scanimate::net scanimate::core opencv_imgproc)
if(SCANIMATE_BUILD_TESTS)
  add_test(NAME bench_protocol_quick COMMAND bench_protocol --quick)
  set_tests_properties(bench_protocol_quick PROPERTIES TIMEOUT 120
    PASS_REGULAR_EXPRESSION "\\{\"masks\": [0-9]+, .*\"message_us\": [0-9.]+\\}")
endif()

# scripts/bench silhouettes: silhouette extraction on one core against the
# simulated studio's ground truth (noise, shadows, flicker).
add_executable(bench_silhouettes silhouettes_bench.cc)
target_link_libraries(bench_silhouettes PRIVATE bench_cli scanimate::acquisition scanimate::sim scanimate::core
  opencv_imgproc)
if(SCANIMATE_BUILD_TESTS)
  add_test(NAME bench_silhouettes_quick COMMAND bench_silhouettes --quick)
  set_tests_properties(bench_silhouettes_quick PROPERTIES TIMEOUT 300 LABELS gl
    PASS_REGULAR_EXPRESSION "\\{\"views\": [0-9]+, \"width\": [0-9]+, \"height\": [0-9]+, \"mpix_per_s\": [0-9.]+, \"cores_at_25fps_vga\": [0-9.]+, \"iou_mean\": [0-9.]+, \"iou_min\": [0-9.]+(, \"cores_at_30fps_1280x1024\": [0-9.]+)?\\}")
endif()

# scripts/bench track: simulated sessions (cached) tracked by the offline
# tracker and scored against their ground truth (issue 11's figures).
add_executable(bench_track track_bench.cc)
target_link_libraries(bench_track PRIVATE bench_cli scanimate::track_session scanimate::tracking
  scanimate::sim scanimate::core opencv_imgproc)
target_compile_definitions(bench_track PRIVATE SCANIMATE_SHARED_DATA="${SCANIMATE_SHARED_DATA}")
if(SCANIMATE_BUILD_TESTS)
  add_test(NAME bench_track_quick COMMAND bench_track --quick --cache ${CMAKE_CURRENT_BINARY_DIR}/track_cache)
  set_tests_properties(bench_track_quick PROPERTIES TIMEOUT 600 LABELS gl
    PASS_REGULAR_EXPRESSION "\\{\"clips\": \\[\"walk\"\\], .*\"one_view_off_mpjpe_mm\": \\[[0-9.null]+\\], \"lost\": \\[[0-9]+\\]\\}")
endif()

# scripts/bench record: the recorder writing sessions while bench:// cameras
# stream pre-rendered frames at the rig's rate (drops, MB/s, cores), the
# replay's decode cost, and the session codec against PNG (issue 10).
add_executable(bench_record record_bench.cc)
target_link_libraries(bench_record PRIVATE bench_cli scanimate::acquisition scanimate::sim scanimate::core
 )
if(SCANIMATE_BUILD_TESTS)
  add_test(NAME bench_record_quick COMMAND bench_record --quick)
  set_tests_properties(bench_record_quick PROPERTIES TIMEOUT 300 LABELS gl
    PASS_REGULAR_EXPRESSION "\\{\"cases\": \\[\"[^]]*\\], \"frames\": \\[[0-9, ]+\\], \"dropped\": \\[[0-9, ]+\\], \"mb_per_s\": \\[[0-9., ]+\\], \"cores\": \\[[0-9., ]+\\], \"bytes_per_frame\": \\[[0-9, ]+\\]\\}")
endif()

# scripts/bench calibration: simulated board footage calibrated and scored
# against its truth; the Pose2Sim demo's intrinsics against its Qualisys file.
add_executable(bench_calibration calibration_bench.cc)
target_link_libraries(bench_calibration PRIVATE bench_cli scanimate::calibration scanimate::sim
  scanimate::core)
target_compile_definitions(bench_calibration PRIVATE SCANIMATE_SHARED_DATA="${SCANIMATE_SHARED_DATA}")
if(SCANIMATE_BUILD_TESTS)
  add_test(NAME bench_calibration_quick COMMAND bench_calibration --quick --no-sim)
  set_tests_properties(bench_calibration_quick PROPERTIES TIMEOUT 300
    PASS_REGULAR_EXPRESSION "\\{\"sim_reproj_px\": null, \"sim_center_err_mm\": null, \"sim_rot_err_deg\": null, \"real_reproj_px\": ([0-9.]+|null), \"real_focal_diff_pct\": ([0-9.]+|null)\\}")
endif()
# The retarget daemon's start-up time and per-frame latency on a 100 K scan
# (docs/retargetd.md "Measured"); the inputs are bench_retarget's cache.
add_executable(bench_retargetd retargetd_bench.cc retarget_workload.cc)
target_link_libraries(bench_retargetd PRIVATE bench_cli scanimate::retarget_daemon scanimate::retarget
  scanimate::sim scanimate::tracking scanimate::net scanimate::core nlohmann_json::nlohmann_json)
target_compile_definitions(bench_retargetd PRIVATE SCANIMATE_SHARED_DATA="${SCANIMATE_SHARED_DATA}")
# The live chain on the demo's workload (docs/live.md "Measured"): the
# daemons as processes, a 100 K and a 300 K scan.
add_executable(bench_live live_bench.cc)
target_link_libraries(bench_live PRIVATE bench_cli scanimate::live scanimate::core)
add_dependencies(bench_live scanimate)
