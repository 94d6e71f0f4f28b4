// renderer.cpp — GL resources, shaders, the draw and the read-back (renderer.hpp).
#include "renderer.hpp"

#include <algorithm>
#include <cstddef>
#include <cmath>
#include <cstring>

#include "gl.hpp"

namespace tao::sim::render {

namespace {

constexpr int kMaxLights = 4;

const char* kVertex = R"(#version 330 core
layout(location = 0) in vec3 a_pos;
layout(location = 1) in vec3 a_normal;
layout(location = 2) in vec2 a_uv;
layout(location = 3) in float a_surface;
uniform mat4 u_model;
uniform mat3 u_normal;
uniform mat4 u_viewproj;
uniform vec3 u_eye;
uniform int u_nlights;
uniform vec4 u_light_pos[4];     // w = 0: direction towards the light; 1: position
uniform vec3 u_light_colour[4];
uniform vec3 u_light_terms[4];   // diffuse, ambient, specular
out vec3 v_light;                // what multiplies the albedo: sum colour (ambient + diffuse n.l)
out vec3 v_spec;                 // what adds to it: sum colour specular (n.h)^32
out vec2 v_uv;
flat out int v_surface;
void main() {
  vec4 p = u_model * vec4(a_pos, 1.0);
  vec3 n = normalize(u_normal * a_normal);
  vec3 view = normalize(u_eye - p.xyz);
  v_light = vec3(0.0);
  v_spec = vec3(0.0);
  for (int i = 0; i < u_nlights; ++i) {
    vec3 l = u_light_pos[i].w > 0.5 ? normalize(u_light_pos[i].xyz - p.xyz) : normalize(u_light_pos[i].xyz);
    float ndl = max(dot(n, l), 0.0);
    float spec = ndl > 0.0 ? pow(max(dot(n, normalize(l + view)), 0.0), 32.0) : 0.0;
    vec3 t = u_light_terms[i];
    v_light += u_light_colour[i] * (t.y + t.x * ndl);
    v_spec += u_light_colour[i] * (t.z * spec);
  }
  v_uv = a_uv;
  v_surface = int(a_surface + 0.5);
  gl_Position = u_viewproj * p;
}
)";

const char* kFragment = R"(#version 330 core
in vec3 v_light;
in vec3 v_spec;
in vec2 v_uv;
flat in int v_surface;
uniform vec3 u_colour;
uniform sampler2D u_tex;
uniform int u_tex_surface;   // 0 none, 1 top, 2 bottom, 3 side, 4 all
out vec4 o_colour;
void main() {
  vec3 albedo = u_colour;
  if (u_tex_surface == 4 || (u_tex_surface != 0 && u_tex_surface == v_surface)) albedo = texture(u_tex, v_uv).rgb;
  o_colour = vec4(albedo * v_light + v_spec, 1.0);
}
)";

bool compile(GLenum type, const char* src, GLuint* out, std::string* err) {
  const GLuint s = glCreateShader(type);
  glShaderSource(s, 1, &src, nullptr);
  glCompileShader(s);
  GLint ok = 0;
  glGetShaderiv(s, GL_COMPILE_STATUS, &ok);
  if (!ok) {
    char log[1024] = {0};
    glGetShaderInfoLog(s, sizeof log, nullptr, log);
    if (err) *err = std::string("GL: shader does not compile: ") + log;
    glDeleteShader(s);
    return false;
  }
  *out = s;
  return true;
}

// Projection of the pinhole (renderer.hpp) into GL's clip space, for the eye frame (x right, y up, z back).
Eigen::Matrix4d projection(const CameraSpec& c) {
  const double w = c.width, h = c.height, n = c.near_m, f = c.far_m;
  Eigen::Matrix4d P = Eigen::Matrix4d::Zero();
  P(0, 0) = 2 * c.fx / w;
  P(0, 2) = 1 - 2 * c.cx / w;
  P(1, 1) = 2 * c.fy / h;
  P(1, 2) = 2 * c.cy / h - 1;
  P(2, 2) = -(f + n) / (f - n);
  P(2, 3) = -2 * f * n / (f - n);
  P(3, 2) = -1;
  return P;
}

}  // namespace

bool Renderer::upload(const Mesh& m) {
  GpuMesh g;
  glGenVertexArrays(1, &g.vao);
  glBindVertexArray(g.vao);
  glGenBuffers(1, &g.vbo);
  glBindBuffer(GL_ARRAY_BUFFER, g.vbo);
  glBufferData(GL_ARRAY_BUFFER, static_cast<GLsizeiptr>(m.vertices.size() * sizeof(Mesh::Vertex)), m.vertices.data(),
               GL_STATIC_DRAW);
  glGenBuffers(1, &g.ebo);
  glBindBuffer(GL_ELEMENT_ARRAY_BUFFER, g.ebo);
  glBufferData(GL_ELEMENT_ARRAY_BUFFER, static_cast<GLsizeiptr>(m.indices.size() * sizeof(uint32_t)), m.indices.data(),
               GL_STATIC_DRAW);
  const GLsizei stride = sizeof(Mesh::Vertex);
  const struct {
    GLint n;
    size_t offset;
  } attr[] = {{3, offsetof(Mesh::Vertex, p)}, {3, offsetof(Mesh::Vertex, n)}, {2, offsetof(Mesh::Vertex, uv)},
              {1, offsetof(Mesh::Vertex, surface)}};
  for (GLuint i = 0; i < 4; ++i) {
    glEnableVertexAttribArray(i);
    glVertexAttribPointer(i, attr[i].n, GL_FLOAT, GL_FALSE, stride, reinterpret_cast<const void*>(attr[i].offset));
  }
  glBindVertexArray(0);
  g.count = static_cast<int>(m.indices.size());
  // Bounding sphere: centre of the vertices' box, radius to the farthest vertex (not minimal; conservative).
  Eigen::Vector3f lo = Eigen::Vector3f::Constant(0), hi = lo;
  for (size_t i = 0; i < m.vertices.size(); ++i) {
    const Eigen::Vector3f p(m.vertices[i].p[0], m.vertices[i].p[1], m.vertices[i].p[2]);
    lo = i ? lo.cwiseMin(p) : p;
    hi = i ? hi.cwiseMax(p) : p;
  }
  const Eigen::Vector3f c = 0.5f * (lo + hi);
  float r2 = 0;
  for (const Mesh::Vertex& v : m.vertices) r2 = std::max(r2, (Eigen::Vector3f(v.p[0], v.p[1], v.p[2]) - c).squaredNorm());
  std::copy(c.data(), c.data() + 3, g.centre);
  g.radius = std::sqrt(r2) * (1 + 1e-5f) + 1e-6f;  // float rounding of the test below: never cull a visible item
  meshes_.push_back(g);
  return true;
}

bool Renderer::init(const std::vector<Mesh>& files, const std::vector<CameraSpec>& cameras, int msaa, bool cull,
                    std::string* err) {
  cameras_ = cameras;
  cull_ = cull;
  GLuint vs = 0, fs = 0;
  if (!compile(GL_VERTEX_SHADER, kVertex, &vs, err) || !compile(GL_FRAGMENT_SHADER, kFragment, &fs, err)) return false;
  program_ = glCreateProgram();
  glAttachShader(program_, vs);
  glAttachShader(program_, fs);
  glLinkProgram(program_);
  glDeleteShader(vs);
  glDeleteShader(fs);
  GLint ok = 0;
  glGetProgramiv(program_, GL_LINK_STATUS, &ok);
  if (!ok) {
    if (err) *err = "GL: shader program does not link";
    return false;
  }
  const GLuint p = program_;
  loc_ = {glGetUniformLocation(p, "u_model"),       glGetUniformLocation(p, "u_normal"),
          glGetUniformLocation(p, "u_viewproj"),    glGetUniformLocation(p, "u_colour"),
          glGetUniformLocation(p, "u_eye"),         glGetUniformLocation(p, "u_tex"),
          glGetUniformLocation(p, "u_tex_surface"), glGetUniformLocation(p, "u_nlights"),
          glGetUniformLocation(p, "u_light_pos"),   glGetUniformLocation(p, "u_light_colour"),
          glGetUniformLocation(p, "u_light_terms")};
  for (int i = 0; i < static_cast<int>(Primitive::kCount); ++i) upload(make_primitive(static_cast<Primitive>(i)));
  for (const Mesh& m : files) upload(m);

  GLint max_samples = 1;
  glGetIntegerv(GL_MAX_SAMPLES, &max_samples);
  msaa_ = std::clamp(msaa, 1, std::max(1, max_samples));
  for (const CameraSpec& c : cameras_) {
    Target t;
    auto renderbuffer = [&](GLenum format, int samples, GLuint* rb) {
      glGenRenderbuffers(1, rb);
      glBindRenderbuffer(GL_RENDERBUFFER, *rb);
      if (samples > 1) glRenderbufferStorageMultisample(GL_RENDERBUFFER, samples, format, c.width, c.height);
      else glRenderbufferStorage(GL_RENDERBUFFER, format, c.width, c.height);
    };
    auto framebuffer = [&](GLuint* fbo, GLuint* colour, GLuint* depth, int samples) {
      glGenFramebuffers(1, fbo);
      glBindFramebuffer(GL_FRAMEBUFFER, *fbo);
      renderbuffer(GL_RGBA8, samples, colour);
      glFramebufferRenderbuffer(GL_FRAMEBUFFER, GL_COLOR_ATTACHMENT0, GL_RENDERBUFFER, *colour);
      renderbuffer(GL_DEPTH_COMPONENT24, samples, depth);
      glFramebufferRenderbuffer(GL_FRAMEBUFFER, GL_DEPTH_ATTACHMENT, GL_RENDERBUFFER, *depth);
      return glCheckFramebufferStatus(GL_FRAMEBUFFER) == GL_FRAMEBUFFER_COMPLETE;
    };
    bool complete = framebuffer(&t.fbo, &t.colour, &t.depth, 1);
    if (msaa_ > 1) complete = complete && framebuffer(&t.fbo_ms, &t.colour_ms, &t.depth_ms, msaa_);
    glGenBuffers(1, &t.pbo);
    glBindBuffer(GL_PIXEL_PACK_BUFFER, t.pbo);
    glBufferData(GL_PIXEL_PACK_BUFFER, static_cast<GLsizeiptr>(c.width) * c.height * 4, nullptr, GL_STREAM_READ);
    glBindBuffer(GL_PIXEL_PACK_BUFFER, 0);
    targets_.push_back(t);
    if (!complete) {
      if (err) *err = "GL: framebuffer of camera '" + c.name + "' incomplete";
      return false;
    }
  }
  glBindFramebuffer(GL_FRAMEBUFFER, 0);
  glPixelStorei(GL_PACK_ALIGNMENT, 1);
  glPixelStorei(GL_UNPACK_ALIGNMENT, 1);
  if (glGetError() != GL_NO_ERROR) {
    if (err) *err = "GL: error while creating the cameras' buffers";
    return false;
  }
  return true;
}

Renderer::~Renderer() {
  for (const GpuMesh& m : meshes_) {
    glDeleteVertexArrays(1, &m.vao);
    glDeleteBuffers(1, &m.vbo);
    glDeleteBuffers(1, &m.ebo);
  }
  for (const Target& t : targets_) {
    const GLuint fbos[] = {t.fbo, t.fbo_ms}, rbs[] = {t.colour, t.depth, t.colour_ms, t.depth_ms};
    glDeleteFramebuffers(2, fbos);
    glDeleteRenderbuffers(4, rbs);
    glDeleteBuffers(1, &t.pbo);
  }
  if (!textures_.empty()) glDeleteTextures(static_cast<GLsizei>(textures_.size()), textures_.data());
  if (program_) glDeleteProgram(program_);
}

void Renderer::draw(const Frame& f, size_t cam) {
  const CameraSpec& c = cameras_[cam];
  const Target& t = targets_[cam];
  glBindFramebuffer(GL_FRAMEBUFFER, msaa_ > 1 ? t.fbo_ms : t.fbo);
  glViewport(0, 0, c.width, c.height);
  glClearColor(f.background[0], f.background[1], f.background[2], 1.0f);
  glClear(GL_COLOR_BUFFER_BIT | GL_DEPTH_BUFFER_BIT);
  // Optical frame -> GL eye frame: y and z flipped.
  const Eigen::Isometry3d& T_wo = f.cameras[cam];
  Eigen::Matrix4d flip = Eigen::Matrix4d::Identity();
  flip(1, 1) = flip(2, 2) = -1;
  const Eigen::Matrix4d vpd = projection(c) * flip * T_wo.inverse().matrix();
  const Eigen::Matrix4f vp = vpd.cast<float>();
  glUniformMatrix4fv(loc_.viewproj, 1, GL_FALSE, vp.data());
  const Eigen::Vector3f eye = T_wo.translation().cast<float>();
  glUniform3fv(loc_.eye, 1, eye.data());
  // The frustum's six planes from the rows of viewproj (Gribb & Hartmann), normalised: n.x + w >= 0 inside.
  Eigen::Matrix<double, 6, 4> planes;
  for (int i = 0; i < 3; ++i) {
    planes.row(2 * i) = vpd.row(3) + vpd.row(i);
    planes.row(2 * i + 1) = vpd.row(3) - vpd.row(i);
  }
  for (int i = 0; i < 6; ++i) planes.row(i) /= planes.row(i).head<3>().norm();
  int bound_mesh = -1, bound_tex = -1;
  for (const DrawItem& d : f.items) {
    const GpuMesh& gm = meshes_[static_cast<size_t>(d.mesh)];
    const Eigen::Map<const Eigen::Matrix4f> model(d.model);
    const Eigen::Vector3d centre = (model * Eigen::Vector4f(gm.centre[0], gm.centre[1], gm.centre[2], 1)).head<3>().cast<double>();
    const double radius = gm.radius * static_cast<double>(std::max({model.col(0).head<3>().norm(),
                                                                     model.col(1).head<3>().norm(),
                                                                     model.col(2).head<3>().norm()}));
    if (cull_ && ((planes.leftCols<3>() * centre + planes.col(3)).array() < -radius).any()) {  // wholly outside
      ++culled_;
      continue;
    }
    ++draws_;
    glUniformMatrix4fv(loc_.model, 1, GL_FALSE, d.model);
    glUniformMatrix3fv(loc_.normal, 1, GL_FALSE, d.normal);
    glUniform3fv(loc_.colour, 1, d.colour);
    glUniform1i(loc_.tex_surface, d.texture >= 0 ? d.surface : 0);
    if (d.texture >= 0 && d.texture != bound_tex) {
      glBindTexture(GL_TEXTURE_2D, textures_[static_cast<size_t>(d.texture)]);
      bound_tex = d.texture;
    }
    if (d.mesh != bound_mesh) {
      glBindVertexArray(gm.vao);
      bound_mesh = d.mesh;
    }
    glDrawElements(GL_TRIANGLES, gm.count, GL_UNSIGNED_INT, nullptr);
  }
  if (msaa_ > 1) {
    glBindFramebuffer(GL_READ_FRAMEBUFFER, t.fbo_ms);
    glBindFramebuffer(GL_DRAW_FRAMEBUFFER, t.fbo);
    glBlitFramebuffer(0, 0, c.width, c.height, 0, 0, c.width, c.height, GL_COLOR_BUFFER_BIT, GL_NEAREST);
  }
  glBindFramebuffer(GL_READ_FRAMEBUFFER, t.fbo);
  glBindBuffer(GL_PIXEL_PACK_BUFFER, t.pbo);
  glReadPixels(0, 0, c.width, c.height, GL_RGBA, GL_UNSIGNED_BYTE, nullptr);  // into the PBO: no wait here
  glBindBuffer(GL_PIXEL_PACK_BUFFER, 0);
}

void Renderer::render(const Frame& f, std::vector<Image>* out) {
  glUseProgram(program_);
  glEnable(GL_DEPTH_TEST);
  glEnable(GL_CULL_FACE);
  glCullFace(GL_BACK);
  glFrontFace(GL_CCW);
  // The frame's textures (a task's per-frame state): re-specified every frame, nearest texel, clamped.
  while (textures_.size() < f.textures.size()) {
    GLuint t = 0;
    glGenTextures(1, &t);
    glBindTexture(GL_TEXTURE_2D, t);
    glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MIN_FILTER, GL_NEAREST);
    glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MAG_FILTER, GL_NEAREST);
    glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_WRAP_S, GL_CLAMP_TO_EDGE);
    glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_WRAP_T, GL_CLAMP_TO_EDGE);
    textures_.push_back(t);
  }
  glActiveTexture(GL_TEXTURE0);
  glUniform1i(loc_.tex, 0);
  for (size_t i = 0; i < f.textures.size(); ++i) {
    const Texture& t = f.textures[i];
    glBindTexture(GL_TEXTURE_2D, textures_[i]);
    glTexImage2D(GL_TEXTURE_2D, 0, GL_RGB8, t.width, t.height, 0, GL_RGB, GL_UNSIGNED_BYTE, f.texels.data() + t.offset);
  }
  // Lights, shared by every camera.
  const int nl = std::min(static_cast<int>(f.lights.size()), kMaxLights);
  float pos[4 * kMaxLights] = {0}, col[3 * kMaxLights] = {0}, terms[3 * kMaxLights] = {0};
  for (int i = 0; i < nl; ++i) {
    const LightState& l = f.lights[static_cast<size_t>(i)];
    std::memcpy(pos + 4 * i, l.pos, sizeof l.pos);
    std::memcpy(col + 3 * i, l.colour, sizeof l.colour);
    terms[3 * i] = l.diffuse;
    terms[3 * i + 1] = l.ambient;
    terms[3 * i + 2] = l.specular;
  }
  glUniform1i(loc_.nlights, nl);
  glUniform4fv(loc_.light_pos, kMaxLights, pos);
  glUniform3fv(loc_.light_colour, kMaxLights, col);
  glUniform3fv(loc_.light_terms, kMaxLights, terms);

  for (size_t i = 0; i < cameras_.size(); ++i) draw(f, i);
  out->resize(cameras_.size());
  for (size_t i = 0; i < cameras_.size(); ++i) {
    const CameraSpec& c = cameras_[i];
    Image& im = (*out)[i];
    im.camera = c.name;
    im.channel = c.channel;
    im.cycle = f.cycle;
    im.utime = f.utime;
    im.width = c.width;
    im.height = c.height;
    im.rgb.resize(static_cast<size_t>(c.width) * c.height * 3);
    glBindBuffer(GL_PIXEL_PACK_BUFFER, targets_[i].pbo);
    const auto* src = static_cast<const uint8_t*>(glMapBuffer(GL_PIXEL_PACK_BUFFER, GL_READ_ONLY));
    if (src) {
      // GL's row 0 is the bottom one; the image's is the top.
      for (int r = 0; r < c.height; ++r) {
        const uint8_t* s = src + static_cast<size_t>(c.height - 1 - r) * c.width * 4;
        uint8_t* d = im.rgb.data() + static_cast<size_t>(r) * c.width * 3;
        for (int x = 0; x < c.width; ++x) {
          d[3 * x] = s[4 * x];
          d[3 * x + 1] = s[4 * x + 1];
          d[3 * x + 2] = s[4 * x + 2];
        }
      }
      glUnmapBuffer(GL_PIXEL_PACK_BUFFER);
    } else {
      std::fill(im.rgb.begin(), im.rgb.end(), 0);
    }
  }
  glBindBuffer(GL_PIXEL_PACK_BUFFER, 0);
  glBindFramebuffer(GL_FRAMEBUFFER, 0);
}

}  // namespace tao::sim::render
