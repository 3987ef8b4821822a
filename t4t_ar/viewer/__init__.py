"""`t4t-ar view`: recordings and live runs in the browser (viser), with a wearer view and the palette panel."""
