"""The offscreen OpenGL context: EGL (MUJOCO_GL=egl, the default; Mesa's software EGL without a
GPU) or OSMesa, one per process, and the error that says what to install when there is none."""

import os

from .settings import RenderError


SOFTWARE_GL = ("llvmpipe", "softpipe", "swrast")  # Mesa's CPU renderers, as GL_RENDERER names them
APT_EGL = "apt-get install -y --no-install-recommends libegl1 libgl1-mesa-dri"
APT_OSMESA = "apt-get install -y --no-install-recommends libosmesa6"
_GL = {"backend": None, "context": None, "size": (0, 0)}


def gl_backend() -> str:
    """The offscreen OpenGL backend MUJOCO_GL asks for: 'egl' (also when unset), 'osmesa' or 'glfw'."""
    name = os.environ.get("MUJOCO_GL", "").strip().lower()
    if name in ("", "egl"):
        return "egl"
    if name in ("osmesa", "glfw", "glx"):
        return "glfw" if name == "glx" else name
    raise RenderError(f"MUJOCO_GL={name!r} cannot render offscreen here; use MUJOCO_GL=egl (the default) "
                      "or MUJOCO_GL=osmesa")


def _gl_error(backend: str, err: Exception) -> RenderError:
    if backend == "egl":
        return RenderError(
            f"no EGL device for offscreen rendering (MUJOCO_GL=egl, the default): {type(err).__name__}: {err}. "
            f"A machine with no GPU needs Mesa's software EGL: `{APT_EGL}` (Debian/Ubuntu); an NVIDIA GPU "
            f"needs its driver's EGL (libEGL_nvidia). Or fall back to OSMesa: `{APT_OSMESA}` and set "
            "MUJOCO_GL=osmesa.")
    if backend == "osmesa":
        return RenderError(f"OSMesa offscreen rendering failed (MUJOCO_GL=osmesa): {type(err).__name__}: {err}. "
                           f"Install it with `{APT_OSMESA}`, or unset MUJOCO_GL to use EGL ({APT_EGL}).")
    return RenderError(f"GLFW could not open an OpenGL context (MUJOCO_GL={backend}; it needs a display): "
                       f"{type(err).__name__}: {err}. On a headless machine unset MUJOCO_GL to use EGL.")


def gl_context(width: int, height: int):
    """Make an OpenGL context current (created once per process) and return it; RenderError if none."""
    backend = gl_backend()
    ctx = _GL["context"]
    if ctx is not None and _GL["backend"] == backend and (backend != "osmesa" or (
            _GL["size"][0] >= width and _GL["size"][1] >= height)):
        ctx.make_current()
        return ctx
    try:
        if backend == "egl":
            from mujoco.egl import GLContext
        elif backend == "osmesa":
            from mujoco.osmesa import GLContext
        else:
            from mujoco.glfw import GLContext
        size = (max(width, 1280), max(height, 960))
        ctx = GLContext(*size)
        ctx.make_current()
    except Exception as err:  # ImportError, OSError, RuntimeError, GLError: all mean "no usable GL"
        raise _gl_error(backend, err) from err
    _GL.update(backend=backend, context=ctx, size=size)
    return ctx


def gl_renderer() -> str:
    """GL_RENDERER of the current context (e.g. 'llvmpipe (LLVM 15.0.6, 256 bits)'); '' if unknown."""
    try:
        from OpenGL import GL

        name = GL.glGetString(GL.GL_RENDERER)
    except Exception:  # PyOpenGL missing or no current context: the renderer is unknown
        return ""
    return name.decode(errors="replace") if isinstance(name, bytes) else str(name or "")


def software_gl() -> bool:
    """Whether the current context renders on the CPU (Mesa's llvmpipe, softpipe or swrast)."""
    name = gl_renderer().lower()
    return any(s in name for s in SOFTWARE_GL)
