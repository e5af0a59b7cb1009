"""HTTP routes: one router per resource; each validates, calls a service, shapes the answer."""
