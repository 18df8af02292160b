"""imitrec: inferring what to imitate (Abdo et al., ICRA 2014)."""
