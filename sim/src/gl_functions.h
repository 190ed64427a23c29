#pragma once
// Internal: the OpenGL 4.5 core entry points the renderer uses, loaded through
// eglGetProcAddress (EGL_KHR_get_all_proc_addresses), so no libGL is linked
// and no loader library is needed. Names shadow the GL API inside
// scanimate::sim::gl.
#include <GL/glcorearb.h>

#include <string>

namespace scanimate::sim::gl {

#define SCANIMATE_GL_FUNCTIONS(X)                                \
  X(PFNGLGETSTRINGPROC, glGetString)                             \
  X(PFNGLGETINTEGERVPROC, glGetIntegerv)                         \
  X(PFNGLGETERRORPROC, glGetError)                               \
  X(PFNGLENABLEPROC, glEnable)                                   \
  X(PFNGLDISABLEPROC, glDisable)                                 \
  X(PFNGLCLEARPROC, glClear)                                     \
  X(PFNGLCLEARCOLORPROC, glClearColor)                           \
  X(PFNGLCLEARDEPTHPROC, glClearDepth)                           \
  X(PFNGLSCISSORPROC, glScissor)                                 \
  X(PFNGLVIEWPORTPROC, glViewport)                               \
  X(PFNGLDEPTHFUNCPROC, glDepthFunc)                             \
  X(PFNGLDEPTHMASKPROC, glDepthMask)                             \
  X(PFNGLCOLORMASKPROC, glColorMask)                             \
  X(PFNGLCULLFACEPROC, glCullFace)                               \
  X(PFNGLFRONTFACEPROC, glFrontFace)                             \
  X(PFNGLPOLYGONOFFSETPROC, glPolygonOffset)                     \
  X(PFNGLCOPYIMAGESUBDATAPROC, glCopyImageSubData)               \
  X(PFNGLREADPIXELSPROC, glReadPixels)                           \
  X(PFNGLPIXELSTOREIPROC, glPixelStorei)                         \
  X(PFNGLFINISHPROC, glFinish)                                   \
  X(PFNGLFLUSHPROC, glFlush)                                     \
  X(PFNGLGENTEXTURESPROC, glGenTextures)                         \
  X(PFNGLDELETETEXTURESPROC, glDeleteTextures)                   \
  X(PFNGLBINDTEXTUREPROC, glBindTexture)                         \
  X(PFNGLACTIVETEXTUREPROC, glActiveTexture)                     \
  X(PFNGLTEXSTORAGE2DPROC, glTexStorage2D)                       \
  X(PFNGLTEXSUBIMAGE2DPROC, glTexSubImage2D)                     \
  X(PFNGLTEXPARAMETERIPROC, glTexParameteri)                     \
  X(PFNGLTEXPARAMETERFVPROC, glTexParameterfv)                   \
  X(PFNGLGENERATEMIPMAPPROC, glGenerateMipmap)                   \
  X(PFNGLGENFRAMEBUFFERSPROC, glGenFramebuffers)                 \
  X(PFNGLDELETEFRAMEBUFFERSPROC, glDeleteFramebuffers)           \
  X(PFNGLBINDFRAMEBUFFERPROC, glBindFramebuffer)                 \
  X(PFNGLFRAMEBUFFERTEXTURE2DPROC, glFramebufferTexture2D)       \
  X(PFNGLCHECKFRAMEBUFFERSTATUSPROC, glCheckFramebufferStatus)   \
  X(PFNGLDRAWBUFFERPROC, glDrawBuffer)                           \
  X(PFNGLREADBUFFERPROC, glReadBuffer)                           \
  X(PFNGLGENBUFFERSPROC, glGenBuffers)                           \
  X(PFNGLDELETEBUFFERSPROC, glDeleteBuffers)                     \
  X(PFNGLBINDBUFFERPROC, glBindBuffer)                           \
  X(PFNGLBINDBUFFERBASEPROC, glBindBufferBase)                   \
  X(PFNGLBUFFERDATAPROC, glBufferData)                           \
  X(PFNGLBUFFERSUBDATAPROC, glBufferSubData)                     \
  X(PFNGLMAPBUFFERRANGEPROC, glMapBufferRange)                   \
  X(PFNGLUNMAPBUFFERPROC, glUnmapBuffer)                         \
  X(PFNGLGENVERTEXARRAYSPROC, glGenVertexArrays)                 \
  X(PFNGLDELETEVERTEXARRAYSPROC, glDeleteVertexArrays)           \
  X(PFNGLBINDVERTEXARRAYPROC, glBindVertexArray)                 \
  X(PFNGLENABLEVERTEXATTRIBARRAYPROC, glEnableVertexAttribArray) \
  X(PFNGLVERTEXATTRIBPOINTERPROC, glVertexAttribPointer)         \
  X(PFNGLCREATESHADERPROC, glCreateShader)                       \
  X(PFNGLSHADERSOURCEPROC, glShaderSource)                       \
  X(PFNGLCOMPILESHADERPROC, glCompileShader)                     \
  X(PFNGLGETSHADERIVPROC, glGetShaderiv)                         \
  X(PFNGLGETSHADERINFOLOGPROC, glGetShaderInfoLog)               \
  X(PFNGLDELETESHADERPROC, glDeleteShader)                       \
  X(PFNGLCREATEPROGRAMPROC, glCreateProgram)                     \
  X(PFNGLATTACHSHADERPROC, glAttachShader)                       \
  X(PFNGLLINKPROGRAMPROC, glLinkProgram)                         \
  X(PFNGLGETPROGRAMIVPROC, glGetProgramiv)                       \
  X(PFNGLGETPROGRAMINFOLOGPROC, glGetProgramInfoLog)             \
  X(PFNGLDELETEPROGRAMPROC, glDeleteProgram)                     \
  X(PFNGLUSEPROGRAMPROC, glUseProgram)                           \
  X(PFNGLGETUNIFORMLOCATIONPROC, glGetUniformLocation)           \
  X(PFNGLGETUNIFORMBLOCKINDEXPROC, glGetUniformBlockIndex)       \
  X(PFNGLUNIFORMBLOCKBINDINGPROC, glUniformBlockBinding)         \
  X(PFNGLUNIFORM1IPROC, glUniform1i)                             \
  X(PFNGLUNIFORM2IPROC, glUniform2i)                             \
  X(PFNGLUNIFORM1UIPROC, glUniform1ui)                           \
  X(PFNGLUNIFORM1FPROC, glUniform1f)                             \
  X(PFNGLUNIFORM2FPROC, glUniform2f)                             \
  X(PFNGLUNIFORM3FPROC, glUniform3f)                             \
  X(PFNGLUNIFORM4FPROC, glUniform4f)                             \
  X(PFNGLUNIFORMMATRIX4FVPROC, glUniformMatrix4fv)               \
  X(PFNGLDRAWELEMENTSPROC, glDrawElements)                       \
  X(PFNGLDRAWARRAYSPROC, glDrawArrays)                           \
  X(PFNGLDRAWBUFFERSPROC, glDrawBuffers)                         \
  X(PFNGLFENCESYNCPROC, glFenceSync)                             \
  X(PFNGLCLIENTWAITSYNCPROC, glClientWaitSync)                   \
  X(PFNGLDELETESYNCPROC, glDeleteSync)

#define SCANIMATE_GL_DECLARE(type, name) extern type name;
SCANIMATE_GL_FUNCTIONS(SCANIMATE_GL_DECLARE)
#undef SCANIMATE_GL_DECLARE

// Loads every entry point once per process (needs an EGL display). False with
// the name of the first missing one.
bool LoadFunctions(std::string* missing);

}  // namespace scanimate::sim::gl
