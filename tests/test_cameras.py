"""The three cameras: folder replay, OpenCV capture, the simulated webcam."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from memory.clock import ManualClock, VirtualClock
from sensors.camera import CameraError
from sensors.folder_camera import FolderCamera
from sensors.opencv_camera import OpenCVCamera
from sensors.simcamera import SimulatedCamera
from sim.render import Renderer
from sim.world import load_world


def _picture(value: int) -> np.ndarray:
    image = np.zeros((12, 16, 3), np.uint8)
    image[:, :, 1] = value
    return image


def test_folder_camera_replays_in_natural_order_then_ends(tmp_path):
    for name, value in (("img10.png", 30), ("img2.png", 20), ("img1.png", 10)):
        cv2.imwrite(str(tmp_path / name), _picture(value))
    (tmp_path / "notes.txt").write_text("not a picture")
    clock = ManualClock(start=5.0)
    camera = FolderCamera(tmp_path, clock)
    seen = []
    for _ in range(3):
        stamp, image = camera.read()
        seen.append((stamp, int(image[0, 0, 1])))
        clock.advance(0.25)
    assert seen == [(5.0, 10), (5.25, 20), (5.5, 30)]
    with pytest.raises(CameraError, match="no more pictures"):
        camera.read()


def test_folder_camera_replays_a_datasets_pictures(tmp_path):
    (tmp_path / "pictures").mkdir()
    cv2.imwrite(str(tmp_path / "pictures" / "000001.png"), _picture(77))
    (tmp_path / "log.csv").write_text("seq,timestamp_s,picture,action,odom_x_mm,odom_y_mm,odom_theta_deg,outcome\n")
    assert int(FolderCamera(tmp_path, ManualClock()).read()[1][0, 0, 1]) == 77


def test_folder_camera_names_a_corrupt_file(tmp_path):
    cv2.imwrite(str(tmp_path / "a.png"), _picture(1))
    (tmp_path / "b.png").write_bytes(b"\x89PNG\r\n\x1a\n garbage, not a picture")
    camera = FolderCamera(tmp_path, ManualClock())
    camera.read()
    with pytest.raises(CameraError) as err:
        camera.read()
    message = str(err.value)
    assert "b.png" in message and "\n" not in message


def test_folder_camera_refuses_missing_or_empty_folders(tmp_path):
    with pytest.raises(CameraError, match="no such folder"):
        FolderCamera(tmp_path / "missing", ManualClock())
    with pytest.raises(CameraError, match="no pictures"):
        FolderCamera(tmp_path, ManualClock())


def test_opencv_camera_on_a_missing_file_is_one_line_naming_it(tmp_path):
    missing = tmp_path / "nowhere.avi"
    with pytest.raises(CameraError) as err:
        OpenCVCamera(str(missing))
    message = str(err.value)
    assert str(missing) in message and "\n" not in message


def test_opencv_camera_reads_a_video_file_then_ends(tmp_path):
    path = tmp_path / "clip.avi"
    writer = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*"MJPG"), 10, (32, 24))
    if not writer.isOpened():
        pytest.skip("this OpenCV build cannot write MJPG video")
    for value in (40, 120):
        writer.write(np.full((24, 32, 3), value, np.uint8))
    writer.release()
    clock = ManualClock(start=1.0)
    camera = OpenCVCamera(path, clock=clock)
    stamp, image = camera.read()
    assert stamp == 1.0 and image.shape == (24, 32, 3) and image.dtype == np.uint8
    camera.read()
    with pytest.raises(CameraError, match="no frame"):
        camera.read()
    camera.close()


class _Body:
    """What SimBody offers the camera: the true pose and the forward speed."""

    def __init__(self, pose):
        self.true_pose = pose
        self.speed_mm_s = 0.0


@pytest.fixture(scope="module")
def renderer():
    return Renderer(load_world("default"), 160, 120)


def test_simulated_camera_stamps_follow_the_clock(renderer):
    clock = ManualClock(start=2.0)
    body = _Body((2000.0, 500.0, 90.0))
    camera = SimulatedCamera(renderer, body, clock, seed=3)
    first_stamp, first = camera.read()
    clock.advance(0.5)
    body.true_pose = (2000.0, 900.0, 90.0)
    second_stamp, second = camera.read()
    assert (first_stamp, second_stamp) == (2.0, 2.5)
    assert first.shape == (120, 160, 3) and first.dtype == np.uint8
    assert np.abs(first.astype(int) - second.astype(int)).mean() > 5  # it followed the robot


def test_simulated_camera_paces_frames_on_the_clock(renderer):
    clock = VirtualClock()
    camera = SimulatedCamera(renderer, _Body((2000.0, 500.0, 90.0)), clock, frame_period_s=0.1)
    stamps = [camera.read()[0] for _ in range(3)]
    assert stamps == pytest.approx([0.0, 0.1, 0.2])


def test_simulated_camera_noise_follows_its_seed(renderer):
    body = _Body((2000.0, 500.0, 90.0))
    a = SimulatedCamera(renderer, body, ManualClock(), seed=1).read()[1]
    b = SimulatedCamera(renderer, body, ManualClock(), seed=1).read()[1]
    c = SimulatedCamera(renderer, body, ManualClock(), seed=2).read()[1]
    assert np.array_equal(a, b)
    assert not np.array_equal(a, c)
