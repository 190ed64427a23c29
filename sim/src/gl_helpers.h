#pragma once
// Internal: the renderer's small OpenGL helpers (programs, textures, static
// meshes, uniform locations). Call with the renderer's context current.
#include <array>
#include <vector>

#include <Eigen/Core>
#include <opencv2/core.hpp>

#include "gl_functions.h"

namespace scanimate::sim::internal {

// A program from vertex and fragment shader sources (each a list of parts);
// throws std::runtime_error with the compiler's log.
GLuint LinkProgram(const std::vector<const char*>& vertex,
                   const std::vector<const char*>& fragment);

// Throws std::runtime_error naming `where` when GL has recorded an error.
void CheckGl(const char* where);

// A mipmapped RGBA8 texture of a BGR image; `repeat`: wrap, else clamp.
GLuint MakeTexture(const cv::Mat& bgr, bool repeat);

// Column-major float copy of a 4x4 matrix for glUniformMatrix4fv.
std::array<float, 16> ToGl(const Eigen::Matrix4d& m);

// A static textured mesh: position, normal, uv interleaved, and indices.
struct TexturedMesh {
  GLuint vao = 0, vbo = 0, ibo = 0;
  GLsizei index_count = 0;
};

// Uploads 8 floats per vertex (position, normal, uv) and the indices.
TexturedMesh UploadTextured(const std::vector<float>& vertices, const std::vector<GLuint>& indices);
void DeleteTextured(TexturedMesh* mesh);

// A linked program and the locations of its uniforms (-1: not used by it).
struct Program {
  GLuint id = 0;
  GLint camera_index = -1, shadow_moments = -1, shadow_from_world = -1, shadows_on = -1,
        source = -1, step_texels = -1, radius = -1, to_light = -1, key_light = -1,
        ambient_light = -1, noise_sigma = -1, noise_key = -1, world_from_model = -1, albedo = -1,
        rest_min = -1, rest_max = -1;

  void Locate() {
    auto at = [&](const char* name) { return gl::glGetUniformLocation(id, name); };
    camera_index = at("camera_index");
    shadow_moments = at("shadow_moments");
    shadow_from_world = at("shadow_from_world");
    shadows_on = at("shadows_on");
    source = at("source");
    step_texels = at("step_texels");
    radius = at("radius");
    to_light = at("to_light");
    key_light = at("key_light");
    ambient_light = at("ambient_light");
    world_from_model = at("world_from_model");
    albedo = at("albedo");
    rest_min = at("rest_min");
    rest_max = at("rest_max");
    const GLuint block = gl::glGetUniformBlockIndex(id, "Cameras");
    if (block != GL_INVALID_INDEX) gl::glUniformBlockBinding(id, block, 0);
  }
};

}  // namespace scanimate::sim::internal
