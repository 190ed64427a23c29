scanimate_add_test(sim_tests SOURCES shapes_test.cc faults_test.cc DEPS scanimate::sim)
scanimate_add_test(people_tests SOURCES people_test.cc DEPS scanimate::sim)
scanimate_add_test(sim_motion_tests SOURCES bvh_test.cc motion_test.cc DEPS scanimate::sim)
