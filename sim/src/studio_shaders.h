#pragma once
// Internal: GLSL 4.50 sources of the studio renderer.
//
// Projection: every vertex goes through the camera model of
// scanimate::Camera::Project (OpenCV k1 k2 p1 p2 k3), so straight edges are
// drawn between exactly projected vertices. Pixel (u, v) of the image is
// window position (u + 0.5, v + 0.5) of its viewport, so image row v is
// framebuffer row v (no flip on readback). Outside the region where the
// distortion is monotonic and past the image (r^2 >= r2_valid), or behind the
// near plane, a vertex uses the pinhole with the distortion's radial factor at
// that border: linear in camera coordinates, so clipping stays correct.

namespace scanimate::sim::shaders {

inline constexpr const char* kCommon = R"(
#version 450 core
struct CameraData {
  mat4 cam_from_world;
  vec4 focal_centre;      // fx fy cx cy
  vec4 k1_k2_p1_p2;
  vec4 k3_r2valid_w_h;    // k3, r2 valid, width, height
  vec4 centre_outer;      // optical centre in the world, outer radial factor
};
layout(std140, binding = 0) uniform Cameras { CameraData cameras[64]; };
uniform int camera_index;
const float kNear = 0.05;
const float kFar = 100.0;
)";

inline constexpr const char* kProject = R"(
vec4 ProjectToClip(vec3 world) {
  CameraData cam = cameras[camera_index];
  vec3 c = (cam.cam_from_world * vec4(world, 1.0)).xyz;
  float z = c.z;
  vec2 f = cam.focal_centre.xy;
  vec2 pc = cam.focal_centre.zw + 0.5;   // principal point in window coordinates
  vec2 size = cam.k3_r2valid_w_h.zw;
  vec2 xy_clip;
  vec2 xn = c.xy / z;
  float r2 = dot(xn, xn);
  if (z > kNear && r2 < cam.k3_r2valid_w_h.y) {
    float k1 = cam.k1_k2_p1_p2.x, k2 = cam.k1_k2_p1_p2.y;
    float p1 = cam.k1_k2_p1_p2.z, p2 = cam.k1_k2_p1_p2.w, k3 = cam.k3_r2valid_w_h.x;
    float radial = 1.0 + ((k3 * r2 + k2) * r2 + k1) * r2;
    float xd = xn.x * radial + 2.0 * p1 * xn.x * xn.y + p2 * (r2 + 2.0 * xn.x * xn.x);
    float yd = xn.y * radial + p1 * (r2 + 2.0 * xn.y * xn.y) + 2.0 * p2 * xn.x * xn.y;
    vec2 window = f * vec2(xd, yd) + pc;
    xy_clip = (2.0 * window / size - 1.0) * z;
  } else {
    float s = cam.centre_outer.w;
    xy_clip = 2.0 * (f * s * c.xy + pc * z) / size - z;
  }
  float zc = z * (kFar + kNear) / (kFar - kNear) - 2.0 * kFar * kNear / (kFar - kNear);
  return vec4(xy_clip, zc, z);
}
)";

inline constexpr const char* kShade = R"(
uniform sampler2D shadow_moments; // blurred (depth, depth^2) seen from the key light
uniform mat4 shadow_from_world;   // world -> [0,1]^3 of the shadow map
uniform int shadows_on;
uniform vec3 to_light;            // unit vector towards the key light
uniform float key_light;          // key light intensity
uniform float ambient_light;      // ambient light

// Key-light visibility in [0,1] of a world point (already moved a little off
// its surface along the normal): a variance shadow map, one filtered fetch
// for any softness (llvmpipe runs both sides of every branch, so the cost
// per pixel must be small everywhere).
float VisibilityAt(vec3 offset_world) {
  vec3 s = (shadow_from_world * vec4(offset_world, 1.0)).xyz;
  vec2 m = texture(shadow_moments, s.xy).xy;
  float d = s.z - m.x;
  float variance = max(m.y - m.x * m.x, 4e-7);
  float p = clamp((variance / (variance + d * d) - 0.3) / 0.7, 0.0, 1.0);  // less light bleeding
  return (d <= 0.0 || shadows_on == 0) ? 1.0 : p;
}

vec3 Shade(vec3 albedo, vec3 world, vec3 normal) {
  vec3 n = normalize(normal);
  if (dot(n, cameras[camera_index].centre_outer.xyz - world) < 0.0) n = -n;
  float ndl = dot(n, to_light);
  float direct = 0.0;
  if (ndl > 0.0) direct = key_light * ndl * VisibilityAt(world + 0.01 * n);
  return albedo * (ambient_light + direct);
}

)";

inline constexpr const char* kPerformerVertex = R"(
layout(location = 0) in vec3 position;  // posed, world
layout(location = 1) in float light;    // ambient + key light through the shadow map
layout(location = 2) in vec3 rest;      // rest-pose position (texture coordinates)
out vec3 rest_position;
out float lighting;
// Lit per vertex, on the CPU once per frame (the light is the same from every
// view): the performer's triangles are about a pixel, so per-pixel lighting
// would look the same and cost far more on llvmpipe; the clothing texture
// stays per pixel.
void main() {
  rest_position = rest;
  lighting = light;
  gl_Position = ProjectToClip(position);
}
)";

inline constexpr const char* kPerformerFragment = R"(
in vec3 rest_position;
in float lighting;
uniform vec3 rest_min;
uniform vec3 rest_max;
layout(location = 0) out vec4 frag;

float Hash(vec3 p) {
  uvec3 q = uvec3(ivec3(floor(p)) + 1048576);
  uint h = (q.x * 73856093u) ^ (q.y * 19349663u) ^ (q.z * 83492791u);
  h = (h ^ (h >> 15u)) * 0x2C1B3C6Du;
  return float(h >> 8u) * (1.0 / 16777216.0);
}

vec3 Clothing(vec3 p) {
  vec3 size = max(rest_max - rest_min, vec3(1e-6));
  float h = (p.y - rest_min.y) / size.y;
  float lateral = abs(p.x - 0.5 * (rest_min.x + rest_max.x)) / size.y;
  float grain = 0.9 + 0.2 * Hash(p * 180.0);  // fine fabric / pore grain, 5.5 mm cells
  if (h > 0.865 || lateral > 0.39) {           // head and neck, hands
    return vec3(0.82, 0.62, 0.50) * (0.95 + 0.1 * Hash(p * 90.0));
  }
  if (h < 0.045) return vec3(0.20, 0.13, 0.09) * grain;  // shoes
  if (h < 0.47) {                                       // denim trousers, twill
    float twill = step(0.5, fract((p.x + p.y + p.z) * 90.0));
    return vec3(0.16, 0.24, 0.45) * (0.85 + 0.2 * twill) * grain;
  }
  // Plaid shirt: bands around the body and up it, on a weave.
  float a = step(0.5, fract(p.y * 11.0));
  float b = step(0.5, fract((p.x + p.z) * 11.0));
  vec3 red = vec3(0.70, 0.16, 0.12), cream = vec3(0.90, 0.84, 0.68), green = vec3(0.12, 0.35, 0.20);
  vec3 base = mix(red, cream, 0.5 * (a + b) * 0.9);
  float line = step(0.92, fract(p.y * 11.0 + 0.3)) + step(0.92, fract((p.x + p.z) * 11.0 + 0.3));
  base = mix(base, green, min(line, 1.0) * 0.8);
  return base * grain;
}

void main() {
  frag = vec4(Clothing(rest_position) * lighting, 1.0);
}
)";

inline constexpr const char* kTexturedVertex = R"(
layout(location = 0) in vec3 position;  // model frame
layout(location = 1) in vec3 normal;    // model frame
layout(location = 2) in vec2 uv;
uniform mat4 world_from_model;
out vec3 world_position;
out vec3 world_normal;
out vec2 texture_uv;
void main() {
  world_position = (world_from_model * vec4(position, 1.0)).xyz;
  world_normal = mat3(world_from_model) * normal;
  texture_uv = uv;
  gl_Position = ProjectToClip(world_position);
}
)";

inline constexpr const char* kTexturedFragment = R"(
in vec3 world_position;
in vec3 world_normal;
in vec2 texture_uv;
uniform sampler2D albedo;
layout(location = 0) out vec4 frag;
void main() {
  vec3 colour = Shade(texture(albedo, texture_uv).rgb, world_position, world_normal);
  frag = vec4(colour, 0.5);  // alpha: drawn, not the performer
}
)";

// The static studio as each camera sees it, rendered once: its fully lit
// colour (composited into every frame) and the key light's share of it, and the
// world position moved 1 cm off the surface along its normal for the shadow
// lookup.
inline constexpr const char* kStudioGbufferFragment = R"(
in vec3 world_position;
in vec3 world_normal;
in vec2 texture_uv;
uniform sampler2D albedo;
layout(location = 0) out vec4 lit;
layout(location = 1) out vec4 direct;
layout(location = 2) out vec4 offset_position;
void main() {
  vec3 n = normalize(world_normal);
  if (dot(n, cameras[camera_index].centre_outer.xyz - world_position) < 0.0) n = -n;
  vec3 a = texture(albedo, texture_uv).rgb;
  vec3 d = a * key_light * max(dot(n, to_light), 0.0);
  lit = vec4(a * ambient_light + d, 0.0);
  direct = vec4(d, 0.0);
  offset_position = vec4(world_position + 0.01 * n, 1.0);
}
)";

inline constexpr const char* kShadowVertex = R"(
#version 450 core
layout(location = 0) in vec3 position;  // model frame
uniform mat4 clip_from_model;
void main() { gl_Position = clip_from_model * vec4(position, 1.0); }
)";

inline constexpr const char* kShadowFragment = R"(
#version 450 core
layout(location = 0) out vec2 moments;
void main() {
  float d = gl_FragCoord.z;
  moments = vec2(d, d * d);
}
)";

}  // namespace scanimate::sim::shaders
