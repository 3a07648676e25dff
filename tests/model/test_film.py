"""FiLM joint-attribute conditioning: z~ = (1 + gamma_j) * z + beta_j from s_j
(paper §3, "Joint-attribute conditioning")."""

import torch

from morphformer.model.film import FiLM

WIDTH = 8


def test_fresh_film_is_the_identity():
    z = torch.randn(2, 3, 4, WIDTH)
    assert torch.equal(FiLM(WIDTH)(z, torch.randn(2, 3, 12)), z)


def test_film_applies_gamma_and_beta_of_each_joints_descriptor():
    film = FiLM(WIDTH)
    torch.nn.init.normal_(film.generator.weight)
    torch.nn.init.normal_(film.generator.bias)
    z = torch.randn(2, 3, 2, 2, WIDTH)  # [b, J, G, 1+M, d]
    descriptors = torch.randn(2, 3, 12)
    gamma, beta = (descriptors @ film.generator.weight.T + film.generator.bias).chunk(2, -1)
    expected = (1 + gamma[:, :, None, None]) * z + beta[:, :, None, None]
    assert torch.allclose(film(z, descriptors), expected, atol=1e-6)


def test_a_joints_descriptor_conditions_only_its_own_tokens():
    film = FiLM(WIDTH)
    torch.nn.init.normal_(film.generator.weight)
    z = torch.randn(1, 3, 2, WIDTH)
    descriptors = torch.randn(1, 3, 12)
    before = film(z, descriptors)
    descriptors[0, 1, 4] += 1.0
    changed = (film(z, descriptors) != before).flatten(2).any(-1)[0]
    assert changed.tolist() == [False, True, False]
