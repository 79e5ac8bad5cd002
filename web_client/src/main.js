import './style.css';
import { App } from './app/App.js';

const params = new URLSearchParams( location.search );
try {

	const app = new App( { baseUrl: params.get( 'server' ) || '', token: params.get( 'token' ) } );
	window.polymorph = app;
	app.start().then( () => {

		document.body.dataset.ready = '1';

	} );

} catch ( e ) {

	// No WebGL, most likely: say so instead of showing an empty page.
	const el = document.createElement( 'div' );
	el.className = 'fatal';
	el.textContent = 'polymorph cannot start: ' + ( e && e.message ? e.message : String( e ) );
	document.body.prepend( el );
	throw e;

}
