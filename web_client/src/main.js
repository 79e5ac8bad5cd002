import './style.css';
import { App } from './app/App.js';

const params = new URLSearchParams( location.search );
const app = new App( { baseUrl: params.get( 'server' ) || '', token: params.get( 'token' ) } );
window.polymorph = app;
app.start().then( () => {

	document.body.dataset.ready = '1';

} );
