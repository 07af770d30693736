"""The hunt service: the paper's scavenger-hunt website as a web application.

People compose hunts, robots download them and upload proofs, people verify the proofs and the
verified finds become the priors the planners use (see ``sh_opt/service/README.md``).

Nothing here is imported by ``import sh_opt``; the dependencies are in the ``service`` extra.
Entry points: :func:`sh_opt.service.app.create_app` and ``sh-opt serve``.
"""
