// crease_view: a window onto a scene to fold paper by hand. The sheet is shaded on both faces
// (cream in front, blue behind, flat per triangle so creases show), an orbit camera looks at
// it, and a Dear ImGui panel plays, steps and resets it, changes the solver live, shows the
// step's profile and metrics, and toggles the world's debug drawing. Headless runs (--frames)
// play a fixed number of frames, replay a --script and write a screenshot and metrics.
#include <GLFW/glfw3.h>

#include <CLI/CLI.hpp>
#include <imgui.h>
#include <backends/imgui_impl_glfw.h>
#include <backends/imgui_impl_opengl3.h>

#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <string>
#include <vector>

#include "tools/render.hpp"
#include "tools/scene_error.hpp"
#include "tools/viewer/camera.hpp"
#include "tools/viewer/session.hpp"

namespace fs = std::filesystem;
using namespace crease;
using namespace crease::view;

namespace {

constexpr int kWidth = 1280, kHeight = 720;

struct Lines {
  std::vector<float> xyz;
  std::vector<uint32_t> rgba;
  std::vector<float> points;
  std::vector<uint32_t> pointRgba;
};

struct Viewer {
  Session session;
  Camera camera;
  bool playing = true;
  float timeScale = 1.0f;
  double owed = 0;  // scene time the frames have asked for and the steps not yet taken (s)
  uint32_t drawFlags = kDrawBoxes | kDrawColliders | kDrawPins;
  enum Drag { kNone, kGrab, kOrbit, kPan } drag = kNone;
  double lastX = 0, lastY = 0;
  std::vector<std::string> scenes;  // the picker's files
  int width = kWidth, height = kHeight;             // the framebuffer's pixels (drawing)
  int windowWidth = kWidth, windowHeight = kHeight;  // the window's (the cursor's coordinates)
  // What the panel asked for, done after the frame (a reload must not pull the world away
  // from under the panel that is drawing it).
  char pendingKey = 0;
  std::string pendingScene;

  bool follow = true;  // the camera keeps the sheet in view until the user moves it

  // Aims at the middle of the sheet and backs off far enough to see all it has covered.
  void frameCamera() {
    if (!session.loaded()) return;
    const auto [lo, hi] = session.bounds();
    camera.target = {0.5f * (lo.x + hi.x), 0.5f * (lo.y + hi.y), 0.5f * (lo.z + hi.z)};
    const float dx = hi.x - lo.x, dy = hi.y - lo.y, dz = hi.z - lo.z;
    camera.distance = std::max(camera.distance, 1.6f * std::max(0.02f, std::sqrt(dx * dx + dy * dy + dz * dz)));
  }
  void load(const fs::path& file, const std::vector<std::string>& overrides) {
    session.load(file, overrides);
    if (!session.error().empty()) std::fprintf(stderr, "crease_view: %s\n", session.error().c_str());
    owed = 0;
    follow = true;
    camera.distance = 0;
    frameCamera();
  }
  // The frame's share of the simulation: steps of the scene's dt for the time asked.
  void advance(double seconds) {
    if (!session.loaded() || !session.error().empty()) return;
    owed += seconds;
    while (owed >= 0.5 * session.scene().dt) {
      owed -= session.scene().dt;
      if (!session.step()) {
        std::fprintf(stderr, "crease_view: %s\n", session.error().c_str());
        break;
      }
    }
  }

  void press(double x, double y, bool pan) {
    if (drag != kNone) return;  // one drag at a time: a second button waits for the first
    lastX = x, lastY = y;
    if (pan) {
      drag = kPan;
    } else if (session.loaded() && session.grab(camera.ray(x, y, windowWidth, windowHeight), camera.basis()[2])) {
      drag = kGrab;
      follow = false;  // the drag's plane is the camera's: hold it still
    } else {
      drag = kOrbit;
    }
  }
  void move(double x, double y) {
    const double dx = x - lastX, dy = y - lastY;
    lastX = x, lastY = y;
    if (drag == kGrab) {
      session.drag(camera.ray(x, y, windowWidth, windowHeight));
    } else if (drag != kNone) {
      follow = false;
    }
    if (drag == kOrbit) {
      camera.yaw -= float(dx) * 0.01f;
      camera.pitch = std::clamp(camera.pitch + float(dy) * 0.01f, -1.55f, 1.55f);
    } else if (drag == kPan) {
      const auto [r, u, f] = camera.basis();
      const float s = camera.distance * 2 * std::tan(0.5f * camera.fovY) / float(windowHeight);
      camera.target = {camera.target.x - s * float(dx) * r.x + s * float(dy) * u.x,
                       camera.target.y - s * float(dx) * r.y + s * float(dy) * u.y,
                       camera.target.z - s * float(dx) * r.z + s * float(dy) * u.z};
    }
  }
  void releaseMouse() {
    session.release();
    drag = kNone;
  }
  void key(char k) {
    switch (k) {
      case ' ': playing = !playing; break;
      case 'S': if (session.loaded()) playing = false, session.step(); break;
      case 'R': load(session.file(), session.overrides()); break;
      case 'B': session.dropBox(); break;
      case 'F': follow = true, camera.distance = 0, frameCamera(); break;
      default: break;
    }
  }
};

void drawSheet(const Session& s) {
  const auto& x = s.positions();
  std::vector<float> vertices, normals;
  vertices.reserve(9 * s.triangles().size());
  normals.reserve(9 * s.triangles().size());
  for (const auto& t : s.triangles()) {
    const Vec3 a = x[t[0]], b = x[t[1]], c = x[t[2]];
    const float ux = b.x - a.x, uy = b.y - a.y, uz = b.z - a.z, vx = c.x - a.x, vy = c.y - a.y, vz = c.z - a.z;
    float n[3] = {uy * vz - uz * vy, uz * vx - ux * vz, ux * vy - uy * vx};
    const float l = std::max(1e-20f, std::sqrt(n[0] * n[0] + n[1] * n[1] + n[2] * n[2]));
    for (const Vec3& p : {a, b, c}) {
      vertices.insert(vertices.end(), {p.x, p.y, p.z});
      normals.insert(normals.end(), {n[0] / l, n[1] / l, n[2] / l});
    }
  }
  const float front[4] = {0.93f, 0.89f, 0.78f, 1}, back[4] = {0.55f, 0.68f, 0.86f, 1};
  const float light[4] = {0.3f, 0.8f, 0.5f, 0}, ambient[4] = {0.25f, 0.25f, 0.25f, 1};
  glEnable(GL_LIGHTING);
  glEnable(GL_LIGHT0);
  glEnable(GL_NORMALIZE);
  glLightModeli(GL_LIGHT_MODEL_TWO_SIDE, GL_TRUE);
  glLightModelfv(GL_LIGHT_MODEL_AMBIENT, ambient);
  glLightfv(GL_LIGHT0, GL_POSITION, light);
  glMaterialfv(GL_FRONT, GL_AMBIENT_AND_DIFFUSE, front);
  glMaterialfv(GL_BACK, GL_AMBIENT_AND_DIFFUSE, back);
  glEnableClientState(GL_VERTEX_ARRAY);
  glEnableClientState(GL_NORMAL_ARRAY);
  glVertexPointer(3, GL_FLOAT, 0, vertices.data());
  glNormalPointer(GL_FLOAT, 0, normals.data());
  glDrawArrays(GL_TRIANGLES, 0, GLsizei(vertices.size() / 3));
  glDisableClientState(GL_NORMAL_ARRAY);
  glDisableClientState(GL_VERTEX_ARRAY);
  glDisable(GL_LIGHTING);
}

void drawDebug(const World& world, uint32_t flags) {
  Lines lines;
  DebugDraw d;
  d.context = &lines;
  d.flags = flags;
  d.line = [](void* c, Vec3 a, Vec3 b, uint32_t rgba) {
    auto& l = *static_cast<Lines*>(c);
    l.xyz.insert(l.xyz.end(), {a.x, a.y, a.z, b.x, b.y, b.z});
    l.rgba.push_back(rgba), l.rgba.push_back(rgba);
  };
  d.point = [](void* c, Vec3 p, uint32_t rgba) {
    auto& l = *static_cast<Lines*>(c);
    l.points.insert(l.points.end(), {p.x, p.y, p.z});
    l.pointRgba.push_back(rgba);
  };
  world.debugDraw(d);
  // 0xRRGGBBAA as bytes R, G, B, A.
  const auto bytes = [](std::vector<uint32_t>& v) {
    for (uint32_t& c : v) c = (c >> 24) | ((c >> 8) & 0xff00u) | ((c << 8) & 0xff0000u) | (c << 24);
  };
  bytes(lines.rgba), bytes(lines.pointRgba);
  glEnableClientState(GL_VERTEX_ARRAY);
  glEnableClientState(GL_COLOR_ARRAY);
  glVertexPointer(3, GL_FLOAT, 0, lines.xyz.data());
  glColorPointer(4, GL_UNSIGNED_BYTE, 0, lines.rgba.data());
  glDrawArrays(GL_LINES, 0, GLsizei(lines.xyz.size() / 3));
  glPointSize(6);
  glVertexPointer(3, GL_FLOAT, 0, lines.points.data());
  glColorPointer(4, GL_UNSIGNED_BYTE, 0, lines.pointRgba.data());
  glDrawArrays(GL_POINTS, 0, GLsizei(lines.points.size() / 3));
  glDisableClientState(GL_COLOR_ARRAY);
  glDisableClientState(GL_VERTEX_ARRAY);
}

void drawScene(Viewer& v) {
  glViewport(0, 0, v.width, v.height);
  glClearColor(0.16f, 0.17f, 0.19f, 1);
  glClear(GL_COLOR_BUFFER_BIT | GL_DEPTH_BUFFER_BIT);
  if (!v.session.loaded()) return;
  glEnable(GL_DEPTH_TEST);
  glMatrixMode(GL_PROJECTION);
  glLoadMatrixf(v.camera.projection(float(v.width) / float(std::max(1, v.height))).data());
  glMatrixMode(GL_MODELVIEW);
  glLoadMatrixf(v.camera.view().data());
  drawSheet(v.session);
  drawDebug(v.session.world(), v.drawFlags);
  glDisable(GL_DEPTH_TEST);
}

void drawPanel(Viewer& v) {
  ImGui::SetNextWindowPos(ImVec2(10, 10), ImGuiCond_FirstUseEver);
  ImGui::SetNextWindowSize(ImVec2(330, 640), ImGuiCond_FirstUseEver);
  ImGui::Begin("crease");
  Session& s = v.session;
  if (!v.scenes.empty()) {
    const std::string current = s.file().filename().string();
    if (ImGui::BeginCombo("scene", current.c_str())) {
      for (const std::string& f : v.scenes)
        if (ImGui::Selectable(f.c_str(), fs::path(f).filename() == s.file().filename())) v.pendingScene = f;
      ImGui::EndCombo();
    }
  }
  if (!s.error().empty()) ImGui::TextColored(ImVec4(1, 0.4f, 0.4f, 1), "%s", s.error().c_str());
  if (!s.solverError().empty()) ImGui::TextColored(ImVec4(1, 0.4f, 0.4f, 1), "%s", s.solverError().c_str());
  if (s.loaded()) {
    if (ImGui::Button(v.playing ? "pause" : "play")) v.pendingKey = ' ';
    ImGui::SameLine();
    if (ImGui::Button("step")) v.pendingKey = 'S';
    ImGui::SameLine();
    if (ImGui::Button("reset")) v.pendingKey = 'R';
    ImGui::SameLine();
    if (ImGui::Button("drop box")) v.pendingKey = 'B';
    ImGui::SliderFloat("time scale", &v.timeScale, 0.05f, 2.0f);
    ImGui::Text("t = %.3f s, %zu particles", s.world().time(), s.positions().size());
    if (ImGui::CollapsingHeader("solver", ImGuiTreeNodeFlags_DefaultOpen)) {
      SolverSettings solver = s.scene().solver;
      bool changed = false;
      int method = int(solver.method), global = int(solver.global);
      changed |= ImGui::Combo("method", &method, "colored-gs\0serial-gs\0jacobi\0pbd\0");
      changed |= ImGui::Combo("global step", &global, "off\0direct\0");
      changed |= ImGui::SliderInt("substeps", &solver.substeps, 1, 64);
      changed |= ImGui::SliderInt("iterations", &solver.iterations, 1, 100);
      changed |= ImGui::SliderFloat("damping (1/s)", &solver.damping, 0.0f, 10.0f);
      solver.method = SolverMethod(method);
      solver.global = GlobalSolve(global);
      if (changed) s.setSolver(solver);
    }
    if (ImGui::CollapsingHeader("last step", ImGuiTreeNodeFlags_DefaultOpen)) {
      const StepRecord& r = s.lastStep();
      const StepProfile& p = r.profile;
      ImGui::Text("step %.3f ms, %d substeps%s", s.lastStepMs(), p.substeps, r.measures.asleep ? ", asleep" : "");
      ImGui::Text("kinematics %.3f  predict %.3f", p.kinematicsMs, p.predictMs);
      ImGui::Text("boxes %.3f  self-collision %.3f", p.boxCollisionMs, p.selfCollisionMs);
      ImGui::Text("solve %.3f  update %.3f  plasticity %.3f", p.solveMs, p.updateMs, p.plasticityMs);
      ImGui::Text("max edge strain %.4f (RMS %.4f)", r.measures.maxEdgeStrain, r.measures.rmsEdgeStrain);
      ImGui::Text("energy %.4g J, bending %.4g J", r.measures.totalEnergy, r.measures.bendingEnergy);
      if (s.scene().foldLine)
        ImGui::Text("fold angle %.1f deg", s.world().foldAngleDeg(s.sheet(), *s.scene().foldLine));
      ImGui::Text("crossing pairs %lld", static_cast<long long>(r.selfIntersections));
    }
    if (ImGui::CollapsingHeader("debug draw", ImGuiTreeNodeFlags_DefaultOpen)) {
      const auto flag = [&](const char* name, uint32_t f) {
        bool on = v.drawFlags & f;
        if (ImGui::Checkbox(name, &on)) v.drawFlags = on ? v.drawFlags | f : v.drawFlags & ~f;
      };
      flag("constraint colours", kDrawConstraintColours);
      flag("creases", kDrawCreases);
      flag("damage", kDrawDamage);
      flag("pins and handles", kDrawPins);
      flag("boxes", kDrawBoxes);
      flag("colliders", kDrawColliders);
    }
  }
  ImGui::TextWrapped("drag the sheet: grab; drag elsewhere: orbit; right drag: pan; wheel: zoom; "
                     "space: play/pause; S: step; R: reset; B: drop a box; F: follow the sheet again");
  ImGui::End();
}

// The scene picker's files: the JSON scenes beside the first scene and one folder down.
std::vector<std::string> sceneFiles(const fs::path& first) {
  std::vector<std::string> files;
  const fs::path dir = first.parent_path().empty() ? fs::path(".") : first.parent_path();
  std::error_code ec;
  for (auto it = fs::recursive_directory_iterator(dir, ec); !ec && it != fs::recursive_directory_iterator(); it.increment(ec)) {
    if (it.depth() >= 1) it.disable_recursion_pending();
    std::error_code fileError;
    if (it->is_regular_file(fileError) && it->path().extension() == ".json" && it->path().filename() != "suite.json")
      files.push_back(it->path().string());
  }
  std::sort(files.begin(), files.end());
  return files;
}

bool writeScreenshot(const fs::path& file, int width, int height) {
  Image image;
  image.width = width, image.height = height;
  image.rgb.resize(size_t(3) * width * height);
  std::vector<uint8_t> rows(image.rgb.size());
  glPixelStorei(GL_PACK_ALIGNMENT, 1);
  glReadBuffer(GL_BACK);
  glReadPixels(0, 0, width, height, GL_RGB, GL_UNSIGNED_BYTE, rows.data());
  for (int y = 0; y < height; ++y)  // OpenGL's rows run bottom up
    std::copy_n(rows.begin() + size_t(3) * width * (height - 1 - y), size_t(3) * width,
                image.rgb.begin() + size_t(3) * width * y);
  std::error_code ec;
  if (file.has_parent_path()) fs::create_directories(file.parent_path(), ec);
  return writePng(file, {image});
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"crease_view: fold paper by hand"};
  std::string sceneFile, screenshot, scriptFile, outDir;
  std::vector<std::string> overrides;
  int64_t frames = 0;
  app.add_option("scene", sceneFile, "scene file (JSON)")->required();
  app.add_option("--set", overrides, "override a scene field: key.path=value (as crease run)");
  app.add_option("--frames", frames, "play this many frames (one scene dt each), then exit")->check(CLI::Range(int64_t(1), int64_t(1) << 40));
  app.add_option("--screenshot", screenshot, "with --frames: write the last frame as this PNG (1280 x 720)");
  app.add_option("--out", outDir, "with --frames: write metrics.json (as crease run) and final.obj here");
  app.add_option("--script", scriptFile, "replay timed mouse and key events (TIME press|move|release X Y, TIME key K)");
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    const int code = app.exit(e);  // the help, or the error and a usage hint
    return code == 0 ? 0 : 2;      // bad input, as for crease
  }
  if (frames == 0 && (!screenshot.empty() || !outDir.empty())) {
    std::fprintf(stderr, "crease_view: --screenshot and --out need --frames\n");
    return 2;
  }
  std::vector<ScriptEvent> script;
  try {
    if (!scriptFile.empty()) script = loadScript(scriptFile);
  } catch (const SceneError& e) {
    std::fprintf(stderr, "crease_view: %s\n", e.what());
    return 2;
  }

  if (!glfwInit()) {
    std::fprintf(stderr, "crease_view: cannot open a window (no display? try xvfb-run)\n");
    return 2;
  }
  glfwWindowHint(GLFW_RESIZABLE, frames > 0 ? GLFW_FALSE : GLFW_TRUE);
  GLFWwindow* window = glfwCreateWindow(kWidth, kHeight, "crease_view", nullptr, nullptr);
  if (!window) {
    std::fprintf(stderr, "crease_view: cannot open a window (no display or no OpenGL? try xvfb-run)\n");
    glfwTerminate();
    return 2;
  }
  glfwMakeContextCurrent(window);
  glfwSwapInterval(frames > 0 ? 0 : 1);
  Viewer viewer;
  glfwSetWindowUserPointer(window, &viewer);
  // The window's own input, unless the panel wants it. Installed before ImGui's backend, which
  // calls them after its own.
  glfwSetMouseButtonCallback(window, [](GLFWwindow* w, int button, int action, int mods) {
    auto& v = *static_cast<Viewer*>(glfwGetWindowUserPointer(w));
    double x, y;
    glfwGetCursorPos(w, &x, &y);
    if (action == GLFW_PRESS && !ImGui::GetIO().WantCaptureMouse)
      v.press(x, y, button != GLFW_MOUSE_BUTTON_LEFT || (mods & GLFW_MOD_SHIFT));
    if (action == GLFW_RELEASE) v.releaseMouse();
  });
  glfwSetCursorPosCallback(window, [](GLFWwindow* w, double x, double y) {
    static_cast<Viewer*>(glfwGetWindowUserPointer(w))->move(x, y);
  });
  glfwSetScrollCallback(window, [](GLFWwindow* w, double, double dy) {
    if (ImGui::GetIO().WantCaptureMouse) return;
    auto& v = *static_cast<Viewer*>(glfwGetWindowUserPointer(w));
    v.camera.distance *= float(std::pow(0.9, dy));
    v.follow = false;
  });
  glfwSetKeyCallback(window, [](GLFWwindow* w, int key, int, int action, int) {
    if (action != GLFW_PRESS || ImGui::GetIO().WantCaptureKeyboard) return;
    auto& v = *static_cast<Viewer*>(glfwGetWindowUserPointer(w));
    if (key == GLFW_KEY_ESCAPE) glfwSetWindowShouldClose(w, 1);
    if (key == GLFW_KEY_SPACE || (key >= GLFW_KEY_A && key <= GLFW_KEY_Z)) v.key(char(key));
  });

  IMGUI_CHECKVERSION();
  ImGui::CreateContext();
  ImGui::GetIO().IniFilename = nullptr;  // no imgui.ini beside the scenes
  ImGui_ImplGlfw_InitForOpenGL(window, true);
  ImGui_ImplOpenGL3_Init("#version 130");

  viewer.scenes = sceneFiles(sceneFile);
  viewer.load(sceneFile, overrides);
  size_t nextEvent = 0;
  double lastTime = glfwGetTime();
  for (int64_t frame = 0; !glfwWindowShouldClose(window) && (frames == 0 || frame < frames); ++frame) {
    glfwPollEvents();
    glfwGetFramebufferSize(window, &viewer.width, &viewer.height);
    glfwGetWindowSize(window, &viewer.windowWidth, &viewer.windowHeight);
    // Scripted input at its scene time, before the frame's step.
    const double now = viewer.session.loaded() ? viewer.session.world().time() : 0;
    for (; nextEvent < script.size() && script[nextEvent].time <= now + 1e-9; ++nextEvent) {
      const ScriptEvent& e = script[nextEvent];
      if (e.kind == ScriptEvent::kPress) viewer.press(e.x, e.y, false);
      if (e.kind == ScriptEvent::kMove) viewer.move(e.x, e.y);
      if (e.kind == ScriptEvent::kRelease) viewer.move(e.x, e.y), viewer.releaseMouse();
      if (e.kind == ScriptEvent::kKey) viewer.key(char(std::toupper(static_cast<unsigned char>(e.key))));
    }
    const double wall = glfwGetTime();
    if (frames > 0)
      viewer.advance(viewer.session.loaded() ? viewer.session.scene().dt : 0);  // one dt a frame
    else if (viewer.playing)
      viewer.advance(std::min(0.1, (wall - lastTime) * viewer.timeScale));
    lastTime = wall;

    if (viewer.follow) viewer.frameCamera();
    drawScene(viewer);
    ImGui_ImplOpenGL3_NewFrame();
    ImGui_ImplGlfw_NewFrame();
    ImGui::NewFrame();
    drawPanel(viewer);
    ImGui::Render();
    ImGui_ImplOpenGL3_RenderDrawData(ImGui::GetDrawData());
    if (frames > 0 && frame + 1 == frames && !screenshot.empty() &&
        !writeScreenshot(screenshot, viewer.width, viewer.height)) {
      std::fprintf(stderr, "crease_view: %s: cannot write\n", screenshot.c_str());
      return 2;
    }
    glfwSwapBuffers(window);
    if (viewer.pendingKey) viewer.key(viewer.pendingKey), viewer.pendingKey = 0;
    if (!viewer.pendingScene.empty()) viewer.load(viewer.pendingScene, {}), viewer.pendingScene.clear();
  }

  if (viewer.session.grabbing()) {  // what a scripted drag did, for its test
    const Vec3 a = viewer.session.grabPoint(), b = viewer.session.dragTarget();
    std::printf("holding particle %u: grabbed at %.9g %.9g %.9g, dragged to %.9g %.9g %.9g\n",
                viewer.session.grabbedParticle(), a.x, a.y, a.z, b.x, b.y, b.z);
  }
  int status = viewer.session.loaded() ? 0 : 2;
  if (!outDir.empty() && viewer.session.loaded()) {
    const Metrics m = viewer.session.metrics();
    try {
      fs::create_directories(outDir);
      writeFileAtomically(fs::path(outDir) / "metrics.json", metricsToJson(m));
      writeObj(fs::path(outDir) / "final.obj", viewer.session.positions(), viewer.session.triangles());
      if (!m.finite) status = 3;
    } catch (const std::exception& e) {  // SceneError, or the folder's filesystem_error
      std::fprintf(stderr, "crease_view: %s\n", e.what());
      status = 2;
    }
  }
  ImGui_ImplOpenGL3_Shutdown();
  ImGui_ImplGlfw_Shutdown();
  ImGui::DestroyContext();
  glfwDestroyWindow(window);
  glfwTerminate();
  return status;
}
