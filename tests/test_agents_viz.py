import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pytest  # noqa: E402

from agents.data.synthetic import SyntheticConfig, simulate_episode  # noqa: E402
from agents.data.windows import episode_windows  # noqa: E402
from agents.viz.camera import Camera  # noqa: E402
from agents.viz.drawings import draw_attention, draw_trajectories  # noqa: E402


def test_projection_geometry():
    cam = Camera(height=88, width=200, fov_deg=90, mount_forward_m=1.5, mount_height_m=1.4, pitch_deg=0.0)
    assert cam.focal_px == pytest.approx(100.0)
    u, v, front = cam.project(np.array([0.0, 2.0, 0.0]), np.array([11.5, 11.5, 101.5]))
    assert front.all()
    assert u[0] == pytest.approx(100.0) and u[1] > 100.0          # x right -> right of centre
    assert v[0] == pytest.approx(44 + 100 * 1.4 / 10) and 44 < v[2] < v[0]   # farther -> nearer the horizon
    down = Camera(88, 200, 90, 1.5, 1.4, pitch_deg=-10.0)
    assert down.project(np.array([0.0]), np.array([11.5]))[1][0] < v[0]   # looking down raises the ground
    assert not cam.project(np.array([0.0]), np.array([1.0]))[2][0]        # behind the camera
    with pytest.raises(ValueError, match="camera attrs lack"):
        Camera.from_attrs({"camera": {"height": 10}})


def test_camera_mount_from_attrs_or_the_vehicle_spec():
    from vtg_gym.vehicles.spec import VEHICLES

    car = VEHICLES["car"].camera
    cam = Camera.from_attrs({"vehicle": "car", "camera": {"height": 88, "width": 200, "fov_deg": 90.0}})
    assert (cam.mount_forward_m, cam.mount_height_m, cam.pitch_deg) == (car.forward_m, car.height_m, car.pitch_deg)
    own = Camera.from_attrs({"vehicle": "car", "camera": {"height": 88, "width": 200, "fov_deg": 90.0,
                                                          "pitch_deg": -3.0}})
    assert own.pitch_deg == -3.0 and own.mount_height_m == car.height_m


def test_ground_truth_projects_onto_the_road_of_the_rendered_image():
    """The body frame (x right) and the camera model agree with what the episode's camera saw."""
    cfg = SyntheticConfig(out="unused", episodes=1, steps=150, height=66, width=150, noise=False, seed=0)
    steps, attrs = simulate_episode(cfg, 0)
    assert attrs["weather"] == "clear_day"
    cam = Camera.from_attrs(attrs)
    w = episode_windows(steps["position"], steps["yaw"], steps["speed"], steps["noise"])
    on_road, off_road = [], []
    for t in range(30, 100, 7):
        img = steps["image"][t].astype(int)
        for dx, store in ((0.0, on_road), (4.5, off_road)):
            u, v, front = cam.project(w.future[t, :12, 0] + dx, w.future[t, :12, 1])
            keep = front & (u >= 0) & (u < cam.width) & (v >= 0) & (v < cam.height)
            px = img[v[keep].astype(int), u[keep].astype(int)]
            store += list(px[:, 1] - px[:, 0])            # green minus red: grass >> 0, asphalt ~ 0
    on_road, off_road = np.array(on_road), np.array(off_road)
    assert len(on_road) > 30 and len(off_road) > 10
    assert np.mean(np.abs(on_road) < 20) > 0.9
    assert np.mean(off_road > 30) > 0.8


def test_drawings_render(tmp_path):
    cam = Camera(44, 100, 90, 1.5, 1.4, -8.0)
    img = np.full((44, 100, 3), 90, np.uint8)
    planned = np.zeros((22, 3))
    planned[:, 1] = np.arange(1, 23) * 1.2
    truth = planned.copy()
    truth[:, 0] = np.linspace(0, -3, 22)
    fig, axes = plt.subplots(1, 2)
    draw_trajectories(axes[0], img, cam, planned, truth, np.full((22, 3), -1.0), command=2, title="straight")
    draw_attention(axes[1], np.full(12, 1 / 12), title="attention")
    fig.savefig(tmp_path / "f.png")
    plt.close(fig)
    assert (tmp_path / "f.png").stat().st_size > 1000
    with pytest.raises(ValueError, match="does not match the camera"):
        draw_trajectories(plt.gca(), np.zeros((10, 10, 3), np.uint8), cam, planned)
