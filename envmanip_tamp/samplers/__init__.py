"""Samplers: the geometric backends that certify the domain's geometric facts.

Each sampler is a plain function over values: it takes the world explicitly, an
explicit ``numpy.random.Generator`` and a `Budget`, and returns an `Outcome`
(its value, or a failure with a reason). `SamplerStats` counts and times calls.
"""
