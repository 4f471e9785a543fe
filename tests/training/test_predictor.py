import numpy as np
import torch

from agents.match import play_game
from agents.predictor import OnlinePredictor, PredictorShape, TrajectoryPredictor, windows
from agents.scripted import GreedyAgent, RandomAgent
from overcooked.features import predictor_features
from overcooked.layouts import LAYOUTS
from overcooked.rules import RulesConfig
from overcooked.snapshot import from_snapshot
from training.algorithms.predictor import PredictorConfig, fit, make_dataset, quality_scores, split


def episode_features(layout, agents, seed, horizon=60):
    rules = RulesConfig(horizon=horizon)
    result = play_game(layout, agents, rules=rules, seed=seed)
    steps = []
    for snapshot, joint in zip(result.history.snapshots, result.history.actions, strict=False):
        state = from_snapshot(layout, snapshot, rules)
        steps.append(predictor_features(layout, state, np.array([joint]))[0])
    return np.stack(steps)


def test_predictor_separates_two_clearly_different_scripted_teams():
    layout = LAYOUTS["cramped_room"]
    teams = [lambda: [GreedyAgent(), GreedyAgent()], lambda: [RandomAgent(), RandomAgent()]]
    features = np.stack([np.stack([episode_features(layout, make(), seed) for seed in range(10)]) for make in teams])
    dataset = make_dataset(features)  # (2 teams, 10 episodes, 60 steps)
    shape = PredictorShape(n_agents=2, n_teams=2, grid_size=5)
    model, report = fit(dataset, shape, PredictorConfig(pool_run="-", max_epochs=15, patience=5, batch=64))
    assert report["test_accuracy"] > 0.9, report
    assert np.array(report["confusion"]).sum() == len(split(dataset, 0)["test"])


def test_split_is_by_episode():
    features = np.zeros((3, 10, 5, 2, 5), dtype=np.int64)
    dataset = make_dataset(features)
    parts = split(dataset, 0)
    episodes = {name: set(dataset.episode[index]) for name, index in parts.items()}
    assert not (episodes["train"] & episodes["test"]) and not (episodes["train"] & episodes["val"])
    assert [len(v) for v in episodes.values()] == [24, 3, 3]


def test_windows_pad_before_the_start_and_hold_the_last_twenty_steps():
    features = np.arange(30 * 2 * 5).reshape(30, 2, 5)
    w, valid = windows(features)
    assert w.shape == (30, 20, 2, 5) and not valid[0].any() and valid[20].all()
    assert valid[3].sum() == 3 and (w[3, -1] == features[2]).all() and (w[25, 0] == features[5]).all()


def test_online_predictor_equals_the_batched_predictor():
    model = TrajectoryPredictor(PredictorShape(n_agents=3, n_teams=4, grid_size=7)).eval()
    rng = np.random.default_rng(1)
    episodes = rng.integers(0, 4, size=(2, 30, 3, 5))
    online = OnlinePredictor(model, games=2)
    for t in range(30):
        c, p = online.current()
        for game in range(2):
            w, valid = windows(episodes[game])
            c_ref, logits = model(torch.as_tensor(w[t : t + 1]), torch.as_tensor(valid[t : t + 1]))
            torch.testing.assert_close(c[game], c_ref[0], atol=1e-5, rtol=1e-5)
            torch.testing.assert_close(p[game], torch.softmax(logits, -1)[0], atol=1e-5, rtol=1e-5)
        online.push(episodes[:, t])
    online.reset(np.array([0]))
    assert not online.valid[0].any() and online.valid[1].all()


def test_quality_scores_are_min_max_normalised():
    assert quality_scores(np.array([[10.0, 30.0], [40.0, 40.0], [0.0, 0.0]])) == [0.5, 1.0, 0.0]
    assert quality_scores(np.array([[5.0], [5.0]])) == [0.5, 0.5]


def test_the_inference_path_equals_the_full_encoder():
    """In eval mode the last layer computes only the summary token; without dropout training mode is the reference."""
    model = TrajectoryPredictor(PredictorShape(n_agents=2, n_teams=5, grid_size=6)).eval()
    x = torch.randint(0, 4, (32, 20, 2, 5))
    valid = torch.rand(32, 20) > 0.4
    valid[:, -1] = True
    full = torch.ones(32, 20, dtype=torch.bool)
    with torch.no_grad():
        fast = [model(x, v)[0] for v in (valid, full)]
        model.train()
        for module in model.modules():
            if isinstance(module, torch.nn.Dropout):
                module.p = 0.0
            if isinstance(module, torch.nn.MultiheadAttention):
                module.dropout = 0.0
        reference = [model(x, v)[0] for v in (valid, full)]
    for got, expected in zip(fast, reference, strict=True):
        torch.testing.assert_close(got, expected, atol=1e-5, rtol=1e-5)


def test_the_summary_layer_written_out_gives_nn_multihead_attentions_numbers_exactly():
    """The eval path's last layer (attention by hand, for speed) is bit for bit the layer's own modules."""
    from agents.predictor import _summary_output

    torch.manual_seed(0)
    layer = TrajectoryPredictor(PredictorShape(n_agents=3, n_teams=5, grid_size=6)).eval().encoder.layers[-1]
    for n in (1, 7, 40):
        x = torch.randn(n, 21, 64)
        padding = torch.cat([torch.zeros(n, 1, dtype=torch.bool), torch.rand(n, 20) < 0.4], dim=1)
        padding[0, 1:] = True  # an empty window: only the summary token is attended to
        for mask in (None, padding):
            with torch.no_grad():
                attended = layer.self_attn(x[:, :1], x, x, key_padding_mask=mask, need_weights=False)[0]
                y = layer.norm1(x[:, :1] + attended)
                expected = layer.norm2(y + layer.linear2(layer.activation(layer.linear1(y))))[:, 0]
                assert torch.equal(_summary_output(layer, x, mask), expected), (n, mask is None)


def test_the_first_layers_fused_kernel_called_directly_gives_the_layers_own_numbers():
    """`_layer_output` skips the layer's Python checks, not its arithmetic: the same numbers, padded or not."""
    from agents.predictor import _layer_output

    torch.manual_seed(0)
    layer = TrajectoryPredictor(PredictorShape(n_agents=2, n_teams=3, grid_size=6)).eval().encoder.layers[0]
    for n in (1, 40):
        x = torch.randn(n, 21, 64)
        padding = torch.cat([torch.zeros(n, 1, dtype=torch.bool), torch.rand(n, 20) < 0.4], dim=1)
        for mask in (None, padding):
            with torch.no_grad():
                assert torch.equal(_layer_output(layer, x, mask), layer(x, src_key_padding_mask=mask))
    with torch.no_grad():
        layer.train()  # training mode (dropout) is the layer's own path
        torch.manual_seed(1)
        expected = layer(x)
        torch.manual_seed(1)
        assert torch.equal(_layer_output(layer, x, None), expected)


def test_the_token_table_gives_the_models_step_tokens():
    """The server's one-lookup tokens (`TokenTable`) are `model.tokens` up to summation order."""
    from agents.predictor import TokenTable

    torch.manual_seed(0)
    for agents, grid in ((2, 5), (3, 9)):
        model = TrajectoryPredictor(PredictorShape(n_agents=agents, n_teams=3, grid_size=grid)).eval()
        features = torch.stack([torch.randint(0, high, (64, agents)) for high in (grid, grid, 4, 4, 6)], dim=-1)
        with torch.no_grad():
            torch.testing.assert_close(TokenTable(model)(features), model.tokens(features), atol=1e-6, rtol=1e-6)
