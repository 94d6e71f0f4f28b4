// gl.hpp — the OpenGL core API as the renderer uses it: glcorearb.h prototypes, resolved by linking libOpenGL
// (libglvnd: it forwards every call to the driver of the context current on the thread, Mesa's or a GPU's).
#pragma once
#ifndef GL_GLEXT_PROTOTYPES
#define GL_GLEXT_PROTOTYPES 1
#endif
#include <GL/glcorearb.h>
