"""The camera's moves: orbit, pan and zoom keep what they promise (closed forms)."""

import math

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from shadelab.scene.camera import POLE, Camera

angles = st.floats(-720, 720, allow_nan=False)


@given(yaw=angles, pitch=st.floats(-80, 80, allow_nan=False))
@settings(max_examples=200, deadline=None)
def test_orbit_keeps_the_distance_to_look_at(yaw, pitch):
    camera = Camera(position=[1.0, 2.0, 6.0], look_at=[0.5, -1.0, 0.0])
    moved = camera.orbit(yaw, pitch)
    assert np.linalg.norm(moved.position - moved.look_at) == pytest.approx(
        np.linalg.norm(camera.position - camera.look_at), rel=1e-12)
    np.testing.assert_array_equal(moved.look_at, camera.look_at)


def test_yaw_turns_about_up_counter_clockwise_seen_from_above():
    camera = Camera(position=[0, 0, 6])
    np.testing.assert_allclose(camera.orbit(90).position, [6, 0, 0], atol=1e-12)
    np.testing.assert_allclose(camera.orbit(360).position, [0, 0, 6], atol=1e-12)
    np.testing.assert_allclose(camera.orbit(30).orbit(60).position, camera.orbit(90).position, atol=1e-12)


def test_pitch_raises_the_camera_and_stops_short_of_the_pole():
    camera = Camera(position=[0, 0, 6])
    np.testing.assert_allclose(camera.orbit(0, 45).position, [0, 6 / math.sqrt(2), 6 / math.sqrt(2)], atol=1e-12)
    top = camera.orbit(0, 200).position
    assert math.degrees(math.acos(top[1] / 6)) == pytest.approx(POLE)
    bottom = camera.orbit(0, -200).position
    assert math.degrees(math.acos(-bottom[1] / 6)) == pytest.approx(POLE)
    Camera(position=top)              # still a valid camera: up is not along the view


def test_pan_moves_eye_and_target_together_in_the_picture_plane():
    camera = Camera(position=[0, 0, 6])
    moved = camera.pan(1.0, 2.0)
    np.testing.assert_allclose(moved.position, [1, 2, 6])
    np.testing.assert_allclose(moved.look_at, [1, 2, 0])
    np.testing.assert_allclose(moved.basis()[2], camera.basis()[2])


def test_zoom_divides_the_distance_or_the_orthographic_height():
    camera = Camera(position=[0, 0, 6], fov=30)
    assert camera.view_height() == pytest.approx(12 * math.tan(math.radians(15)))
    assert camera.zoom(2).view_height() == pytest.approx(camera.view_height() / 2)
    flat = Camera(position=[0, 0, 6], projection="orthographic", ortho_height=3.0)
    assert flat.zoom(1.5).view_height() == pytest.approx(2.0)
