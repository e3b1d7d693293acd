"""fbrl.bn against the C++ command line (`fbrl bn sample|score|mcmc`) on the same data."""

import csv
import io
import json
import math

import numpy as np
import pytest

import fbrl
import fbrl.bn as bn


@pytest.fixture(scope="module")
def asia(asia_path):
    return bn.read_bif(asia_path)


def csv_to_array(text, net):
    rows = list(csv.reader(io.StringIO(text)))
    header, body = rows[0], rows[1:]
    assert header == net.variables
    states = net.states
    return np.array([[states[j].index(v) for j, v in enumerate(r)] for r in body], dtype=np.int32)


def test_network_names_and_cpts(asia):
    assert asia.variables == ["asia", "tub", "smoke", "lung", "bronc", "either", "xray", "dysp"]
    assert asia.states[0] == ["yes", "no"]
    either = asia.index("either")
    assert asia.parents(either) == [asia.index("tub"), asia.index("lung")]
    cpt = asia.cpt("either")
    assert cpt.shape == (2, 2, 2)
    # axes follow parents(): tub then lung; either = yes whenever tub or lung is yes
    assert cpt[0, 1, 0] == 1.0 and cpt[1, 0, 0] == 1.0 and cpt[1, 1, 0] == 0.0
    np.testing.assert_allclose(cpt.sum(axis=-1), 1.0, rtol=0, atol=1e-12)
    assert not cpt.flags.writeable
    with pytest.raises(ValueError):
        cpt[0, 0, 0] = 0.5


def test_sample_equals_cli(asia, asia_path, cli):
    data = asia.sample(300, seed=7)
    assert data.shape == (300, 8) and np.issubdtype(data.dtype, np.integer)
    out = cli("bn", "sample", "--network", asia_path, "--rows", 300, "--seed", 7).stdout
    np.testing.assert_array_equal(data, csv_to_array(out, asia))
    np.testing.assert_array_equal(data, asia.sample(300, seed=7))  # same seed, same rows
    assert not np.array_equal(data, asia.sample(300, seed=8))


def same_double(a, b):
    return abs(a - b) <= 2 * math.ulp(b)


def write_csv(path, data, net):
    with open(path, "w", newline="") as f:
        w = csv.writer(f, lineterminator="\n")
        w.writerow(net.variables)
        for r in data:
            w.writerow([net.states[j][v] for j, v in enumerate(r)])


@pytest.mark.parametrize("score,ess", [("bdeu", 1.0), ("bdeu", 10.0), ("k2", 1.0), ("bde", 5.0)])
def test_bd_score_equals_cli(asia, asia_path, cli, tmp_path, score, ess):
    data = asia.sample(500, seed=3)
    csv_path = tmp_path / "asia.csv"
    write_csv(csv_path, data, asia)
    parents = {"tub": ["asia"], "lung": ["smoke"], "either": ["tub", "lung"], "dysp": ["bronc"],
               "xray": ["either", "smoke"]}
    structure = tmp_path / "structure.txt"
    structure.write_text("".join(f"{c}: {' '.join(p)}\n" for c, p in parents.items()))
    args = ["bn", "score", "--data", csv_path, "--structure", structure, "--score", score,
            "--ess", ess, "--json"]
    if score == "bde":
        args += ["--prior", asia_path]
    expected = json.loads(cli(*args).stdout)
    prior = asia if score == "bde" else None
    for source in (str(csv_path), csv_path, data):  # CSV path (str, PathLike) and numpy array
        total, families = bn.bd_score(source, parents, score=score, ess=ess,
                                      prior=prior if prior is not None or source is not data else asia)
        # The same C++ computation on the same counts. The CLI prints JSON numbers with
        # nlohmann's shortest-digits algorithm, which is not always round-trip exact (we saw
        # -101.02883122413792 printed as -101.0288312241379, one ulp off), so the printed value
        # is compared to within 2 ulp, not bit for bit.
        assert same_double(total, expected["score"])
        for f, v in zip(families.tolist(), asia.variables):
            assert same_double(f, expected["families"][v]), v
        assert total == sum(families.tolist())


def test_bd_score_structure_forms_agree(asia):
    data = asia.sample(200, seed=1)
    by_name = bn.bd_score(data, {"lung": ["smoke"]}, prior=asia).total
    by_index = bn.bd_score(data, {3: [2]}, prior=asia).total
    lists = [[], [], [], [2], [], [], [], []]
    assert by_name == by_index == bn.bd_score(data, lists, prior=asia).total
    # the network itself as the structure
    assert bn.bd_score(data, asia, prior=asia).total == bn.bd_score(data, asia.structure,
                                                                     prior=asia).total


def test_structure_mcmc_equals_cli(asia, tmp_path, cli):
    data = asia.sample(400, seed=11)
    csv_path = tmp_path / "asia.csv"
    write_csv(csv_path, data, asia)
    res = bn.structure_mcmc(data, iterations=2000, burn_in=200, seed=5, prior=asia)
    out = json.loads(cli("bn", "mcmc", "--data", csv_path, "--iterations", 2000, "--burn-in", 200,
                         "--seed", 5, "--json").stdout)
    assert res.edge_probability.shape == (8, 8)
    names = asia.variables
    for e in out["edges"]:
        assert same_double(res.edge_probability[names.index(e["from"]), names.index(e["to"])],
                           e["probability"])
    assert same_double(res.acceptance_rate, out["acceptance_rate"])
    assert same_double(res.best_score, out["best"]["score"])
    assert np.all(np.diag(res.edge_probability) == 0.0)


def test_bif_round_trip(asia, tmp_path):
    path = tmp_path / "copy.bif"
    bn.write_bif(asia, str(path))
    back = bn.read_bif(str(path))
    assert back.variables == asia.variables and back.states == asia.states
    for v in asia.variables:
        assert back.parents(v) == asia.parents(v)
        np.testing.assert_array_equal(back.cpt(v), asia.cpt(v))
    assert bn.parse_bif(asia.to_bif()).variables == asia.variables


def test_structure_edits_and_proposals():
    # Every node by its node id: 2 inputs (nodes 0, 1), 3 outputs (nodes 2, 3, 4).
    s = bn.Structure([2, 2], [2, 2, 3])
    s.apply(bn.Edit("add", 0, 2))
    s.apply(bn.Edit("add", 2, 3))  # output node 2 -> output node 3
    assert s.parents(3) == [2] and s.num_edges == 2
    assert s.edges() == [(0, 2), (2, 3)]
    assert s.has_edge(2, 3) and not s.has_edge(3, 2)
    assert s.creates_cycle(3, 2)
    cyc = bn.Edit("add", 3, 2)  # node 3 -> node 2 closes a cycle
    assert not s.can_apply(cyc)
    with pytest.raises(fbrl.InvalidArgumentError):
        s.apply(cyc)
    assert s.parents(2) == [0]  # unchanged
    for bad in (lambda: s.parents(1), lambda: s.has_edge(0, 5),
                lambda: s.apply(bn.Edit("add", 0, 1))):
        with pytest.raises(fbrl.InvalidArgumentError, match="not an output node"):
            bad()  # an input node is no child
    s.set_parents(4, [1, 3])
    assert s.parent_lists() == [[0], [2], [1, 3]]  # entry k: node 2 + k
    prior = bn.StructurePrior(2, 3)
    prior.set_edge_probability(1, 4, 1.0)
    assert prior.edge_probability(1, 4) == 1.0 and prior.edge_probability(0, 4) == 0.5
    assert all(2 <= child <= 4 and parent != child for parent, child in prior.candidates())
    rng = bn.Rng(1)
    for _ in range(20):
        p = bn.propose_toggle(s, prior, rng)
        assert p.edit.kind in ("add", "remove") and 2 <= p.edit.child <= 4
        if p.legal:
            t = s.copy()
            t.apply(p.edit)
            assert t.num_edges == s.num_edges + (1 if p.edit.kind == "add" else -1)
            assert t.has_edge(p.edit.parent, p.edit.child) == (p.edit.kind == "add")
    # Per-node in-degree bounds: node 3 may have no parent, node 2 keeps the common bound.
    prior.set_max_in_degree(2)
    prior.set_max_in_degree(3, 0)
    assert prior.max_in_degree(2) == 2 and prior.max_in_degree(3) == 0
    assert not prior.admits(s)  # s gives node 3 a parent
    with pytest.raises(fbrl.InvalidArgumentError, match="child 5 is not an output node"):
        prior.set_max_in_degree(5, 1)


def test_bad_input_raises_with_message(asia, tmp_path):
    with pytest.raises(FileNotFoundError, match="cannot open file '/nonexistent.bif'"):
        bn.read_bif("/nonexistent.bif")
    with pytest.raises(fbrl.Error):
        bn.read_bif("/nonexistent.bif")
    bad = tmp_path / "bad.bif"
    bad.write_text("variable x { type discrete [ 2 ] { a, b }; }\nprobability ( y ) { table 1; }\n")
    with pytest.raises(fbrl.ParseError, match="bad.bif:2"):
        bn.read_bif(str(bad))
    data = asia.sample(10, seed=1)
    data[4, 2] = 5
    with pytest.raises(ValueError, match=r"row 4, column 2 \('smoke'\): value 5 outside \[0, 2\)"):
        bn.bd_score(data, {}, prior=asia)
    with pytest.raises(ValueError, match="unknown score 'bogus'"):
        bn.bd_score(asia.sample(5, seed=1), {}, score="bogus")
    with pytest.raises(ValueError, match="2-D array"):
        bn.bd_score(np.zeros(5, dtype=int), {})
    with pytest.raises(ValueError, match="needs a prior network"):
        bn.bd_score(asia.sample(5, seed=1), {}, score="bde")
    with pytest.raises(ValueError):
        bn.bd_score(asia.sample(5, seed=1), {"nosuch": []}, prior=asia)
    with pytest.raises(ValueError, match="data: expected integers, got an array of dtype float64"):
        bn.bd_score(np.zeros((3, 2)) + 0.5, {})  # floats are not silently truncated


def test_numpy_arrays_in_and_out(asia):
    data = asia.sample(200, seed=4)
    assert data.dtype == np.int32 and data.flags.c_contiguous
    original = data.copy()
    ref = bn.bd_score(data, asia, prior=asia).total
    # any integer dtype and layout is accepted and gives the same score; the input is not changed
    for variant in (data.astype(np.int64), data.astype(np.uint8), np.asfortranarray(data),
                    data.tolist()):
        assert bn.bd_score(variant, asia, prior=asia).total == ref
    np.testing.assert_array_equal(data, original)
    # families come back as a float64 array, one per variable, that the caller owns
    fam = bn.bd_score(data, asia, prior=asia).families
    assert fam.dtype == np.float64 and fam.shape == (8,) and fam.flags.writeable
    # structure MCMC's matrix is indexed [parent, child] by the data's columns
    res = bn.structure_mcmc(data, iterations=100, burn_in=0, seed=1, prior=asia)
    assert res.variables == asia.variables and res.edge_probability.shape == (8, 8)


def test_networks_from_arrays_paths_and_pickles(tmp_path, asia_path):
    import pathlib
    import pickle

    net = bn.Network([("rain", ["no", "yes"]), ("wet", 2)],
                     cpts={"rain": [0.8, 0.2], "wet": [[0.9, 0.1], [0.2, 0.8]]},
                     parents={"wet": ["rain"]}, name="lawn")
    assert net.parents("wet") == [0] and net.states[0] == ["no", "yes"]
    assert np.allclose(net.cpt("wet"), [[0.9, 0.1], [0.2, 0.8]])
    # log P(rain=yes, wet=1) = log 0.2 + log 0.8
    assert abs(net.log_probability(np.array([1, 1])) - np.log(0.16)) < 1e-12
    bn.write_bif(net, tmp_path / "lawn.bif")  # a pathlib.Path
    back = bn.read_bif(tmp_path / "lawn.bif")
    assert back.to_bif() == net.to_bif()
    with pytest.raises(fbrl.InvalidArgumentError, match=r"cpts\['wet'\]: shape \(2,\) where \(2, 2\)"):
        bn.Network([("rain", 2), ("wet", 2)], cpts={"rain": [1, 1], "wet": [1, 1]},
                   parents={"wet": ["rain"]})
    with pytest.raises(fbrl.InvalidArgumentError, match="no CPT for 'wet'"):
        bn.Network([("rain", 2), ("wet", 2)], cpts={"rain": [1, 1]})
    # Pickles: a static network, a 2-slice one and structures come back equal.
    asia = bn.read_bif(pathlib.Path(asia_path))
    assert pickle.loads(pickle.dumps(asia)) == asia
    model = fbrl.domains.make("factored-tiger", tiger_features=1).true_model(0)
    assert pickle.loads(pickle.dumps(model)) == model
    assert pickle.loads(pickle.dumps(asia.structure)) == asia.structure


def _sample_csv(cli, asia_path, tmp_path, rows=500, seed=3):
    data = tmp_path / "d.csv"
    cli("bn", "sample", "--network", asia_path, "--rows", rows, "--seed", seed, "--output", data)
    return data


@pytest.mark.parametrize("method", ["hc", "tabu"])
def test_structure_search_equals_bn_learn(cli, asia_path, tmp_path, method):
    data = _sample_csv(cli, asia_path, tmp_path)
    (tmp_path / "white.txt").write_text("asia -> tub\n")
    (tmp_path / "black.txt").write_text("smoke -> lung\n")
    extra = ["--restarts", 2, "--perturbation", 3, "--seed", 5] if method == "hc" else \
        ["--tabu-length", 5, "--patience", 4]
    j = json.loads(cli("bn", "learn", "--data", data, "--method", method, "--max-parents", 2,
                       "--whitelist", tmp_path / "white.txt", "--blacklist",
                       tmp_path / "black.txt", "--json", *extra).stdout)
    common = dict(max_parents=2, whitelist=[("asia", "tub")], blacklist=[("smoke", "lung")])
    if method == "hc":
        r = bn.hill_climb(data, restarts=2, perturbation=3, seed=5, **common)
    else:
        r = bn.tabu_search(data, tabu_length=5, patience=4, **common)
    assert r.parents == j["parents"]
    assert r.score == j["score"] and r.objective == j["log_posterior"]
    assert (r.moves, r.climbs, r.structure.num_edges) == (j["moves"], j["climbs"], j["edges"])
    # CPT fitting: the BIF `bn learn --format bif` writes.
    out = tmp_path / "learned.bif"
    cli("bn", "learn", "--data", data, "--method", method, "--max-parents", 2, "--whitelist",
        tmp_path / "white.txt", "--blacklist", tmp_path / "black.txt", "--output", out, *extra)
    assert bn.fit_cpts(data, r.structure).to_bif() == out.read_text()


def test_order_mcmc_equals_bn_mcmc_sampler_order(cli, asia_path, tmp_path):
    data = _sample_csv(cli, asia_path, tmp_path)
    j = json.loads(cli("bn", "mcmc", "--data", data, "--sampler", "order", "--iterations", 200,
                       "--burn-in", 50, "--seed", 4, "--max-parents", 2, "--json").stdout)
    r = bn.order_mcmc(data, iterations=200, burn_in=50, seed=4, max_parents=2)
    names = r.variables
    got = {(names[p], names[c]): r.edge_probability[p, c]
           for p in range(len(names)) for c in range(len(names)) if r.edge_probability[p, c] > 0}
    want = {(e["from"], e["to"]): e["probability"] for e in j["edges"]}
    assert got == want and r.acceptance_rate == j["acceptance_rate"]


def test_compare_equals_bn_compare(cli, asia_path, tmp_path):
    data = _sample_csv(cli, asia_path, tmp_path, rows=200)
    learned = tmp_path / "l.bif"
    cli("bn", "learn", "--data", data, "--output", learned)
    j = json.loads(cli("bn", "compare", asia_path, learned, "--json").stdout)
    truth = bn.read_bif(asia_path)
    got = bn.compare(truth.structure, bn.read_bif(learned).structure)
    assert got == j
    assert bn.compare(truth.structure, truth.structure)["shd"] == 0
    with pytest.raises(fbrl.InvalidArgumentError, match="compare: structures of"):
        bn.compare(truth.structure, bn.Structure([], [2, 2]))


def test_compiled_functions_have_signatures():
    import inspect

    sig = inspect.signature(bn.hill_climb)
    assert list(sig.parameters)[:3] == ["data", "score", "ess"]
    assert sig.parameters["restarts"].default == 0 and sig.parameters["score"].default == "bdeu"
    assert inspect.signature(bn.read_bif).parameters["path"].default is inspect.Parameter.empty
    assert list(inspect.signature(fbrl.experiments.run_seeds).parameters) == ["seed", "run"]
    assert bn.hill_climb.__doc__ == fbrl._fbrl.bn.hill_climb.__doc__
