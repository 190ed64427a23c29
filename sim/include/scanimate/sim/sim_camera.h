#pragma once
// sim://: the live simulated studio as a camera backend (acquisition's
// camera.h). It lives here, not in acquisition/, so that a capture host's
// acquire daemon need not carry the renderer; a program that wants sim://
// calls RegisterSimCameraBackend once at start-up (an explicit call: a
// static library's self-registration would be dropped by the linker).
//
// sim://?camera=K[&width=W&height=H&performer=average&triangles=20000&fps=25
//        &frames=N&cameras=8&seed=1&bayer=0&rate=fps|fast]
namespace scanimate::sim {

void RegisterSimCameraBackend();

}  // namespace scanimate::sim
