"""Clips and stills to files: H.264 MP4 through mediapy, PNG. Importing this module points mediapy
at imageio-ffmpeg's binary, so that mediapy.read_video and write_video need no ffmpeg installed by hand."""

from typing import Callable, Optional

import imageio_ffmpeg
import mediapy

from .settings import RenderError

# mediapy finds its ffmpeg on PATH; point it at imageio-ffmpeg's binary (a dependency)
mediapy.set_ffmpeg(imageio_ffmpeg.get_ffmpeg_exe())


def write_video(path, frames, fps: float, progress: Optional[Callable[[int, int], None]] = None,
                total: Optional[int] = None) -> int:
    """Encode frames (an iterable of equal RGB arrays) to H.264 MP4 with mediapy; returns the count."""
    count, writer = 0, None
    try:
        for frame in frames:
            if writer is None:
                h, w = frame.shape[:2]
                if h % 2 or w % 2:
                    raise RenderError(f"H.264 needs an even width and height; the frames are {w}×{h}")
                writer = mediapy.VideoWriter(path, shape=(h, w), fps=fps, codec="h264", crf=23)
                writer.__enter__()
            writer.add_image(frame)
            count += 1
            if progress:
                progress(count, total)
    finally:
        if writer is not None:
            writer.__exit__(None, None, None)
    return count


def write_still(path, image):
    mediapy.write_image(path, image)
